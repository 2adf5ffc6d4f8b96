"""The peer tests' fixtures (a seeded random model bank) for the ROS 2 tests too."""

from tests.peer.conftest import bank_path, log_dir  # noqa: F401 - pytest fixtures
