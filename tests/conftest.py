"""Shared fixtures: the read-only ``../shared`` material, skipped cleanly when absent."""

from __future__ import annotations

from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip("../shared is not present")
    return SHARED


@pytest.fixture(scope="session")
def tsplib_dir(shared_dir: Path) -> Path:
    path = shared_dir / "data" / "tsplib"
    if not path.is_dir():
        pytest.skip("../shared/data/tsplib is not present")
    return path


@pytest.fixture(scope="session")
def reference_files(shared_dir: Path) -> list[Path]:
    files = sorted((shared_dir / "data" / "reference").glob("*.npz"))
    if not files:
        pytest.skip("no reference fronts in ../shared/data/reference")
    return files
