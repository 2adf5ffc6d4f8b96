"""The paper's studies, each one module with ``run(ctx) -> StudyResult``.

``registry.STUDIES`` lists them in the order ``swarm eval all`` runs them; adding a study is
one entry there. Nothing here imports the simulator: episodes come from the
:class:`~swarm.studies.context.EpisodeSource` the caller (``swarm_cli``) hands in.
"""
