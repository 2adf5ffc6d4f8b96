"""Fixtures of the simulator tests: the peers' small random model bank."""

from tests.peer.conftest import bank_path  # noqa: F401  (re-exported fixture)
