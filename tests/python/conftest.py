import json
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(pathlib.Path(__file__).parent))


@pytest.fixture(scope="session")
def plant_fmu():
    path = ROOT / "target" / "fmu" / "FesPlant.fmu"
    assert path.exists(), f"{path} missing: run scripts/build-fmus"
    return str(path)


@pytest.fixture(scope="session")
def controller_fmu():
    path = ROOT / "target" / "fmu" / "FesController.fmu"
    assert path.exists(), f"{path} missing: run scripts/build-fmus"
    return str(path)


@pytest.fixture(scope="session")
def paper_tables():
    return json.loads((ROOT / "orchestrator" / "data" / "paper-tables.json").read_text())


@pytest.fixture(scope="session")
def fes_ilc():
    path = ROOT / "target" / "release" / "fes-ilc"
    assert path.exists(), f"{path} missing: run cargo build --release -p orchestrator"
    return str(path)
