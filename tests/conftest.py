"""Shared fixtures.

Tests that need the dissertation's data or the benchmark models look for the
read-only ``shared/`` folder beside the repository (``../shared``) and skip
only when it (or the data set's own folder in it) is absent.  A file missing
inside a folder that is there is a broken copy: the test fails on it rather
than skipping, so a partly copied data folder cannot pass quietly.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

# as the command line does (engine.cli.main): one BLAS thread for the many
# small products of the solvers, unless the caller chose otherwise
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest

try:
    from hypothesis import settings as hypothesis_settings
except ImportError:  # a dev extra; the property tests import it themselves
    pass
else:
    # No example database, so no run replays examples an earlier one saved; and
    # Hypothesis's other files (its cache of the constants in the code under test)
    # go to a temporary folder removed at exit, not to .hypothesis/ in the repository.
    hypothesis_settings.register_profile("kbsdm", database=None)
    hypothesis_settings.load_profile("kbsdm")
    if "HYPOTHESIS_STORAGE_DIRECTORY" not in os.environ:
        _hypothesis_home = tempfile.mkdtemp(prefix="kbsdm-hypothesis-")
        os.environ["HYPOTHESIS_STORAGE_DIRECTORY"] = _hypothesis_home
        atexit.register(shutil.rmtree, _hypothesis_home, ignore_errors=True)

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip("../shared is absent")
    return SHARED


@pytest.fixture(scope="session")
def models_dir(shared_dir: Path) -> Path:
    path = shared_dir / "models"
    if not path.is_dir():
        pytest.skip("../shared/models is absent")
    return path


@pytest.fixture(scope="session")
def mpi_dir(shared_dir: Path) -> Path:
    """``../shared/data/mpi``; skips only when that folder is absent."""
    path = shared_dir / "data" / "mpi"
    if not path.is_dir():
        pytest.skip("../shared/data/mpi is absent")
    return path


@pytest.fixture(scope="session")
def sinapov14_dir(mpi_dir: Path) -> Path:
    """The Sinapov14 data set in ``../shared/data/mpi``; a missing file in it fails, not skips."""
    path = mpi_dir / "sinapov14_icra2014"
    counts = path / "confusion_matrices_train12.csv"
    assert counts.is_file(), f"../shared/data/mpi is here but lacks {counts.relative_to(mpi_dir)}"
    return path
