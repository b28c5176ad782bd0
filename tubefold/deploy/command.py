"""One scene deployed as ``tubefold deploy SCENE.toml`` does it (:func:`deploy_scene`):
the scene and its ``[run]`` table read (:func:`tubefold.deploy.scene.read_scene`), the
case run (:func:`tubefold.deploy.engines.planar.run`), its histories and pictures
written, its summary made (:meth:`tubefold.deploy.recorder.Deployment.summary`); and the
summary as text (:func:`summary_text`).  ``examples/zfold_deployment.py`` calls it too.

``[run]``: ``engine`` ("planar", the default, or "mujoco": :mod:`tubefold.deploy.engines.
mujoco`, the scene's [mujoco] group), ``law`` ("library", or the path of TubeKink.fmu or
TubeKinkNative.fmu, FMI 2.0 or 3.0, relative to the scene file; with MuJoCo the FMU the
plugin hosts, default TubeKinkNative.fmu, and "library" the library's law in a Python
callback), ``interface`` ("co-simulation" or "model-exchange"; with MuJoCo also "auto",
the default), ``step`` [s] (default 1e-4; MuJoCo's unless the scene's ``timestep``),
``until`` ("deployed" or "settled"), ``t_max`` [s], ``gas`` (planar engine: the path of
TubeGas.fmu, relative to the scene file, for the scene's one control volume instead of
the library's gas).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional, Union

from .engines.planar import INTERFACES, run
from .recorder import Deployment
from .scene import SceneError, ZFold, read_scene

__all__ = ["deploy_scene", "summary_text", "RUN_KEYS", "ENGINES"]

#: The keys of a scene file's [run] table.
RUN_KEYS = ("engine", "law", "interface", "step", "until", "t_max", "gas")
#: The engines a scene may run in.
ENGINES = ("planar", "mujoco")


def _positive(name: str, x) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and x > 0):
        raise SceneError(f"{name}: must be a number > 0 [s], got {x!r}")
    return float(x)


def deploy_scene(scene: Union[str, Path, ZFold], out: Optional[Union[str, Path]] = None, *,
                 step: Optional[float] = None, law: Optional[str] = None, interface: Optional[str] = None,
                 until: Optional[str] = None, t_max: Optional[float] = None, table_format: str = "parquet",
                 plots: bool = True, gif: bool = False, label: Optional[str] = None, engine: Optional[str] = None,
                 mjcf: Optional[Union[str, Path]] = None, gas: Optional[str] = None) -> tuple[Deployment, dict]:
    """Deploy ``scene`` (a TOML file, or a :class:`ZFold` with the run given here), write
    ``histories.parquet`` (or ``.csv``), ``zfold_shapes.png`` and ``zfold_histories.png``
    (and ``zfold_deployment.gif``) into ``out`` (default ``dist/SCENE-NAME``); the
    arguments given override the [run] table (their paths are relative to the working
    directory, the scene's to the scene file; ``gas``: TubeGas.fmu).  ``engine`` "mujoco": MuJoCo (no
    pictures: its viewer draws the model; ``mjcf``: write the model there too, as
    MuJoCo steps it on its own).  Returns the deployment and its summary (with
    ``written``: the files).  SceneError naming the field for a bad scene or run."""
    if isinstance(scene, ZFold):
        zfold, settings, base, name = scene, {}, Path("."), "scene"
    else:
        zfold, settings = read_scene(scene)
        base, name = Path(scene).parent, Path(scene).stem
    for key in settings:
        if key not in RUN_KEYS:
            raise SceneError(f"run.{key}: unknown (known: {', '.join(RUN_KEYS)})")
    given = {"engine": engine, "law": law, "interface": interface, "step": step, "until": until, "t_max": t_max,
             "gas": gas}
    # the scene's paths are relative to the scene file, the ones given here to the working directory
    bases = {key: (Path(".") if given[key] is not None else base) for key in ("law", "gas")}
    base = bases["law"]
    settings.update({k: v for k, v in given.items() if v is not None})
    which = settings.get("engine", "planar")
    if which not in ENGINES:
        raise SceneError(f"run.engine: must be one of {', '.join(ENGINES)}; got {which!r}")
    if which == "mujoco":
        if settings.get("gas") is not None:
            raise SceneError("run.gas: TubeGas.fmu drives the planar engine; with MuJoCo the library's gas "
                             "sets the plugin's pressure")
        return _deploy_mujoco(zfold, settings, base, name, out, table_format, mjcf)
    if mjcf is not None:
        raise SceneError("--mjcf writes the MuJoCo model: it needs engine = 'mujoco'")
    choice = settings.get("law", "library")
    if not isinstance(choice, str) or not (choice == "library" or choice.endswith(".fmu")):
        raise SceneError(f"run.law: must be 'library' or the path of an .fmu, got {choice!r}")
    if choice != "library":
        choice = str(base / choice)
        if not Path(choice).is_file():
            raise SceneError(f"run.law: {choice!r} is not a file")
    way = settings.get("interface", "co-simulation")
    if way not in INTERFACES:
        raise SceneError(f"run.interface: must be one of {', '.join(INTERFACES)}; got {way!r}")
    h = _positive("run.step", settings.get("step", 1e-4))
    kw = {"t_max": _positive("run.t_max", settings["t_max"])} if settings.get("t_max") is not None else {}
    gas = settings.get("gas")
    if gas is not None:
        if not isinstance(gas, str) or not gas.endswith(".fmu"):
            raise SceneError(f"run.gas: must be the path of TubeGas.fmu, got {gas!r}")
        kw["gas"] = str(bases["gas"] / gas)
        if not Path(kw["gas"]).is_file():
            raise SceneError(f"run.gas: {kw['gas']!r} is not a file")
    d = run(zfold, choice, h, until=settings.get("until"), interface=way, **kw)
    directory = Path(out) if out is not None else Path("dist") / name
    directory.mkdir(parents=True, exist_ok=True)
    written = [d.write_histories(directory / "histories", table_format)]
    if plots:
        from . import plots as pictures

        label = label or ("the library law" if choice == "library" else f"{Path(choice).name} by {way}")
        written += [pictures.plot_shapes(d, directory / "zfold_shapes.png", label),
                    pictures.plot_histories(d, directory / "zfold_histories.png")]
        if gif:
            written.append(pictures.write_gif(d, directory / "zfold_deployment.gif", label))
    summary = d.summary()
    summary["written"] = [str(p) for p in written]
    return d, summary


def _deploy_mujoco(zfold: ZFold, settings: dict, base: Path, name: str, out, table_format: str, mjcf) -> tuple:
    """The scene in MuJoCo (:func:`tubefold.deploy.engines.mujoco.deploy`): the law's FMU in
    the plugin (default TubeKinkNative.fmu), or "library" in a Python callback."""
    try:
        from .engines import mujoco as engine
    except ImportError as exc:  # pragma: no cover - mujoco missing
        raise SceneError(f"run.engine = 'mujoco' needs the 'mujoco' extra ({exc}): pip install 'tubefold[mujoco]'") \
            from None
    choice = settings.get("law")
    law, fmu = "plugin", None
    if choice == "library":
        law = "callback"
    elif choice is not None:
        if not isinstance(choice, str) or not choice.endswith(".fmu"):
            raise SceneError(f"run.law: must be 'library' or the path of an .fmu, got {choice!r}")
        fmu = str(base / choice)
        if not Path(fmu).is_file():
            raise SceneError(f"run.law: {fmu!r} is not a file")
    way = settings.get("interface", "auto")
    if way not in engine.INTERFACES:
        raise SceneError(f"run.interface: must be one of {', '.join(engine.INTERFACES)}; got {way!r}")
    h = _positive("run.step", settings.get("step", 1e-4))
    kw = {"t_max": _positive("run.t_max", settings["t_max"])} if settings.get("t_max") is not None else {}
    d = engine.deploy(zfold, h, law=law, fmu=fmu, interface=way, until=settings.get("until"), **kw)
    directory = Path(out) if out is not None else Path("dist") / name
    directory.mkdir(parents=True, exist_ok=True)
    written = [d.write_histories(directory / "histories", table_format)]
    if mjcf is not None:
        written.append(engine.write_mjcf(mjcf, zfold, d.step, law=law, fmu=fmu or (engine.default_fmu()
                                                                                  if law == "plugin" else None),
                                         interface=way))
    summary = d.summary()
    summary["written"] = [str(p) for p in written]
    return d, summary


def summary_text(s: dict) -> str:
    """A deployment's summary (:meth:`Deployment.summary`) as lines of text."""
    def num(x, fmt=".6g"):
        return "none" if x is None else format(x, fmt)

    lines = [f"deployed at {num(s['deploy_time'])} s (folds: " + ", ".join(num(x, ".5g") for x in s["fold_times"])
             + " s)" + (f", settled at {num(s['settle_time'])} s" if s["until"] == "settled" else ""),
             f"  {s['steps']} steps ({s['event_steps']} at events, {s['impacts']} stop impacts), {s['law']}, "
             f"h = {s['step']:g} s, {s['wall_s']:.2f} s wall",
             f"energy book: balance {s['energy_error']:.2e} of the pressure's work at the end, "
             f"{s['max_energy_error']:.2e} the largest over the run"]
    b, c, x = s["base_peaks"], s["collapse"], s["first_crossing"]
    lines.append(f"base reaction peaks: |F| {b['force']:.4g} N, |M| {b['moment']:.4g} N m; "
                 + (f"beyond 2 M_w(p) (collapse at the clamp) from t = {c['first_time']:.4g} s, "
                    f"largest ratio {num(c['max_ratio'], '.3g')}" if c["first_time"] is not None
                    else f"within 2 M_w(p) (largest ratio {num(c['max_ratio'], '.3g')})"))
    lines.append("first crossing: none" if x is None else
                 f"first crossing: segments {x['segments'][0]} and {x['segments'][1]} at t = {x['time']:.4g} s")
    if "contacts" in s:
        c = s["contacts"]
        first = "none" if c["first_time"] is None else f"the first at {c['first_time']:.4g} s"
        lines.append(f"contacts: {c['pairs']} pairs touched ({c['episodes']} times; {first}), largest "
                     f"penetration {1e3 * c['max_penetration']:.3g} mm (margin {1e3 * c['margin']:.3g} mm); lost in "
                     f"contacts and limits {s['energy']['contact_J']:.4g} J")
    if "gas" in s:
        g = s["gas"]
        lines.append(f"gas: mass {g['mass_start']:.4g} kg + supplied {g['mass_supplied']:.4g} kg = "
                     f"{g['mass_end']:.4g} kg; gauge pressure {g['pressure_start']:.4g} Pa at the start, peak "
                     f"{g['pressure_peak']:.4g} Pa, {g['pressure_end']:.4g} Pa at the end")
    lines += [f"wrote {p}" for p in s.get("written", [])]
    return "\n".join(lines) + "\n"
