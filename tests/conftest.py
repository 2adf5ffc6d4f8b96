"""Suite-wide fixtures."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator

import pytest


@pytest.fixture(scope="session", autouse=True)
def _temp_files_under_pytests_basetemp(tmp_path_factory: pytest.TempPathFactory
                                       ) -> Iterator[None]:
    """Every temporary file of the run, ours and our child processes' (a demo's log
    directory, a fleet's certificates), goes under pytest's own base directory, which pytest
    prunes to the last few runs: a suite run leaves nothing behind in the system's /tmp."""
    base = tmp_path_factory.mktemp("tmp", numbered=False)
    saved_env, saved_dir = os.environ.get("TMPDIR"), tempfile.tempdir
    os.environ["TMPDIR"] = str(base)
    tempfile.tempdir = str(base)
    try:
        yield
    finally:
        tempfile.tempdir = saved_dir
        if saved_env is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = saved_env
