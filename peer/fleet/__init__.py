"""Fleet security: certificates, access-control policy and per-member Zenoh configs.

Nothing here imports Zenoh: the CLI (``swarm fleet``) calls it to enrol members, and the
session-opening commands call :mod:`peer.fleet.check` before any session opens. All the
cryptography is the ``cryptography`` library's; Zenoh's TLS (rustls) and its access control
do the rest at run time.
"""
