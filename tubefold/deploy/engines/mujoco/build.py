"""Build the MuJoCo engine plugin ``tubefold.fmu_joint`` (``plugin/*.c``) against the
installed MuJoCo, and find a build that fits it.

``build_plugin(out_dir)`` (behind ``tubefold build-mujoco-plugin [--out DIR]``) compiles
the C files with the machine's C compiler ($CC, else gcc) into
``out_dir/libtubefold_fmu_joint.so``, against the headers and ``libmujoco`` of the
``mujoco`` Python package (a plugin must be built for the MuJoCo it is loaded into) and
the FMI 2.0 headers fmpy ships; it links zlib (the FMU's unpacking) and libdl.
``plugin_library()`` returns a build for the MuJoCo imported now, from the user's cache
(``$TUBEFOLD_CACHE``, else ``$XDG_CACHE_HOME/tubefold`` or ``~/.cache/tubefold``, one
folder per MuJoCo version and source hash), building it there if there is none;
``load_plugin()`` loads it into MuJoCo once per process (``mujoco.mj_loadPluginLibrary``).
Needs the ``mujoco`` extra and a C compiler with zlib's header (Debian: zlib1g-dev).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Optional, Sequence

__all__ = ["build_plugin", "plugin_library", "load_plugin", "mujoco_paths", "PLUGIN_NAME", "LIBRARY_NAME",
           "C_SOURCES", "HEADERS", "CFLAGS"]

HERE = Path(__file__).resolve().parent
SOURCE_DIR = HERE / "plugin"
#: The plugin's name in MJCF (``<plugin plugin="tubefold.fmu_joint">``).
PLUGIN_NAME = "tubefold.fmu_joint"
LIBRARY_NAME = "libtubefold_fmu_joint.so"
C_SOURCES = ("fmu_joint.c", "power.c", "fmu_library.c", "fmu_description.c", "fmu_unzip.c")
HEADERS = ("fmu_library.h", "fmu_description.h", "fmu_unzip.h")
#: -fexceptions: MuJoCo's Python bindings turn mju_error into a C++ exception, which
#: unwinds through the plugin's frames.
CFLAGS = ("-O2", "-Wall", "-Wextra", "-Werror", "-std=c99", "-fPIC", "-shared", "-fexceptions",
          "-fvisibility=hidden")

_loaded: dict[str, Path] = {}


def mujoco_paths() -> tuple[Path, Path, str]:
    """(include directory, libmujoco path, version) of the ``mujoco`` package; ImportError
    without it, RuntimeError if the package has no headers or library."""
    import mujoco

    root = Path(mujoco.__file__).resolve().parent
    include = root / "include"
    libs = sorted(root.glob("libmujoco.so*")) or sorted(root.glob("libmujoco*.dylib"))
    if not (include / "mujoco" / "mjplugin.h").is_file() or not libs:
        raise RuntimeError(f"the mujoco package in {root} has no include/mujoco/mjplugin.h or libmujoco: "
                           "a plugin cannot be built against it")
    return include, libs[0], mujoco.__version__


def _fmi_headers() -> Path:
    from ....fmu_src.native.build import fmi_include_dir

    return fmi_include_dir()


def _source_hash() -> str:
    h = hashlib.sha256()
    for name in sorted(C_SOURCES + HEADERS):
        h.update(name.encode() + b"\0" + (SOURCE_DIR / name).read_bytes())
    return h.hexdigest()[:16]


def build_plugin(out_dir: str | Path = "dist", *, cc: Optional[str] = None,
                 extra_flags: Sequence[str] = ()) -> Path:
    """Compile the plugin into ``out_dir/libtubefold_fmu_joint.so`` and return its path.
    Raises RuntimeError if the compiler is missing, fails or prints anything (a warning
    is a failure), ImportError without mujoco or fmpy."""
    include, libmujoco, _ = mujoco_paths()
    fmi = _fmi_headers()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / LIBRARY_NAME
    cc = cc or os.environ.get("CC") or "gcc"
    with tempfile.TemporaryDirectory(prefix="tubefold_plugin_", dir=out_dir) as tmp:
        partial = Path(tmp) / LIBRARY_NAME
        cmd = [cc, *CFLAGS, *extra_flags, f"-I{SOURCE_DIR}", f"-I{include}", f"-I{fmi}",
               *(str(SOURCE_DIR / f) for f in C_SOURCES), "-o", str(partial), str(libmujoco),
               f"-Wl,-rpath,{libmujoco.parent}", "-lz", "-ldl", "-lpthread", "-lm"]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True)
        except FileNotFoundError:
            raise RuntimeError(f"C compiler {cc!r} not found (set CC)") from None
        if res.returncode != 0 or res.stdout.strip() or res.stderr.strip() or not partial.is_file():
            hint = " (zlib's header: Debian zlib1g-dev)" if "zlib.h" in res.stderr else ""
            raise RuntimeError(f"compiling {LIBRARY_NAME} failed ({res.returncode}){hint}: {' '.join(cmd)}\n"
                               f"{res.stdout}{res.stderr}")
        os.replace(partial, target)
    return target


def cache_dir() -> Path:
    """Where :func:`plugin_library` keeps its builds."""
    env = os.environ.get("TUBEFOLD_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tubefold"


def plugin_library(*, build: bool = True) -> Path:
    """A build of the plugin for the MuJoCo imported now: the cached one for this MuJoCo
    version and these sources, built there first if there is none (``build=False``:
    FileNotFoundError instead)."""
    _, _, version = mujoco_paths()
    folder = cache_dir() / f"mujoco-{version}-plugin-{_source_hash()}"
    path = folder / LIBRARY_NAME
    if path.is_file():
        return path
    if not build:
        raise FileNotFoundError(f"no build of {LIBRARY_NAME} for MuJoCo {version} in {folder}: "
                                "run tubefold build-mujoco-plugin")
    return build_plugin(folder)


def load_plugin(path: str | Path | None = None) -> Path:
    """Load the plugin library (``path``, default :func:`plugin_library`) into MuJoCo, once
    per process; returns its path.  ``tubefold.fmu_joint`` is then known to the MJCF
    compiler."""
    import mujoco

    path = Path(path) if path is not None else plugin_library()
    key = str(path.resolve())
    if PLUGIN_NAME in _loaded:
        return _loaded[PLUGIN_NAME]
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such plugin library")
    mujoco.mj_loadPluginLibrary(key)
    _loaded[PLUGIN_NAME] = path
    return path


def main(argv: Optional[Sequence[str]] = None) -> int:  # pragma: no cover - python -m
    import argparse

    ap = argparse.ArgumentParser(prog="python -m tubefold.deploy.engines.mujoco.build")
    ap.add_argument("--out", default="dist")
    args = ap.parse_args(argv)
    print(build_plugin(args.out))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
