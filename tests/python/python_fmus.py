"""FMUs written in Python with pythonfmu, for the tests: building them, and the
environment a non-Python host (fes-ilc) needs to run them."""

import os
import pathlib
import subprocess
import sys
import sysconfig

import pytest

NO_SHARED_LIBPYTHON = "this Python has no shared libpython, which a non-Python host needs to run a pythonfmu FMU"


def shared_libpython():
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    path = pathlib.Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    return path if path.exists() else None


def skip_without_shared_libpython():
    if shared_libpython() is None:
        pytest.skip(NO_SHARED_LIBPYTHON)


def build(folder, name, source, exporter="pythonfmu"):
    """`name`.fmu built in `folder` from the class `name` in `source` by `exporter`
    (pythonfmu: FMI 2.0, pythonfmu3: FMI 3.0)."""
    folder = pathlib.Path(folder)
    (folder / f"{name}.py").write_text(source)
    subprocess.run([sys.executable, "-m", exporter, "build", "-f", f"{name}.py", "-d", "."],
                   cwd=folder, check=True, capture_output=True)
    return folder / f"{name}.fmu"


def host_environment():
    """The environment for fes-ilc running a pythonfmu FMU: a pythonfmu binary expects
    the Python runtime in the host process, and this Python's packages on its path."""
    return dict(os.environ, LD_PRELOAD=str(shared_libpython()),
                PYTHONPATH=os.pathsep.join(p for p in sys.path if p))


def build3(folder, name, source):
    """`name`.fmu (FMI 3.0) built in `folder` with pythonfmu3 from the class `name` in `source`."""
    return build(folder, name, source, exporter="pythonfmu3")
