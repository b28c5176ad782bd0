"""TubeKink.fmu: the build, modelDescription.xml, the FMU's contents, run-time isolation."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tubefold.fmu_src.models.TubeKink.variables import PARTITIONS as PARTITIONS_BY_CODE

OUTPUTS = ("M", "Q", "delta", "M_star", "Q_star", "dM_dphi", "V", "dV_dphi")
PARAMETERS = ("R0", "L", "partition", "phi_reg")


@pytest.fixture(scope="module")
def md_xml(tubekink_fmu):
    with zipfile.ZipFile(tubekink_fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.fixture(scope="module")
def variables(md_xml):
    return {sv.get("name"): sv for sv in md_xml.find("ModelVariables")}


def test_build_writes_tubekink_fmu(tubekink_fmu):
    assert tubekink_fmu.name == "TubeKink.fmu" and tubekink_fmu.is_file()


def test_fmpy_validate_reports_no_problems(tubekink_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(tubekink_fmu)) == []
    fmpy_cli = Path(sys.executable).with_name("fmpy")
    if fmpy_cli.exists():
        res = subprocess.run([str(fmpy_cli), "validate", str(tubekink_fmu)], capture_output=True, text=True)
        assert res.returncode == 0, res.stdout + res.stderr
        assert "No problems found" in res.stdout


def test_co_simulation_flags_and_identity(md_xml):
    assert md_xml.get("fmiVersion") == "2.0"
    assert md_xml.get("modelName") == "TubeKink"
    assert md_xml.get("generationDateAndTime") is None  # the file depends on the content only
    uuid.UUID(md_xml.get("guid"))
    cs = md_xml.find("CoSimulation")
    assert cs.get("modelIdentifier") == "TubeKink"
    assert cs.get("needsExecutionTool") == "true"  # a Python interpreter with numpy (README, Native hosts)
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"
    assert cs.get("canGetAndSetFMUstate") == "true"
    assert cs.get("canSerializeFMUstate") == "true"
    assert md_xml.find("ModelExchange") is None
    de = md_xml.find("DefaultExperiment")
    assert float(de.get("startTime")) == 0.0 and float(de.get("stopTime")) > 0 and float(de.get("stepSize")) > 0


def _guid(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml")).get("guid")


def _tables(fmu: Path, folder: Path) -> dict:
    with zipfile.ZipFile(fmu) as z:
        for p in PARTITIONS_BY_CODE:
            (folder / f"{p}.npz").write_bytes(z.read(f"resources/_tubekink_rt/tables/{p}.npz"))
    return {p: folder / f"{p}.npz" for p in PARTITIONS_BY_CODE}


def test_guid_comes_from_the_content(tubekink_fmu, tmp_path):
    """Two builds of the same content give the same GUID (and the same bytes); a table
    changed by one ulp in one coefficient changes the GUID."""
    from tubefold.fmu_src.python.build import assemble_fmu, build_fmu, runtime_modules
    from tubefold.joint import KINK_TABLE_KIND, KINK_TABLE_POLYNOMIALS
    from tubefold.piecewise import PiecewisePolynomial, load_polynomials, save_polynomials

    again = build_fmu(tmp_path / "again")
    assert _guid(again) == _guid(tubekink_fmu)
    assert again.read_bytes() == tubekink_fmu.read_bytes()

    tables = _tables(tubekink_fmu, tmp_path)
    meta, polys = load_polynomials(tables["wrinkled"], KINK_TABLE_POLYNOMIALS, KINK_TABLE_KIND)
    coeffs = polys["moment"].coeffs.copy()
    coeffs[3, 2] = np.nextafter(coeffs[3, 2], np.inf)
    polys["moment"] = PiecewisePolynomial(polys["moment"].breaks, coeffs)
    save_polynomials(tables["wrinkled"], meta, polys)
    changed = assemble_fmu(tmp_path / "changed", tables=tables, runtime_modules=runtime_modules(),
                           version=md_version(tubekink_fmu))
    assert _guid(changed) != _guid(tubekink_fmu)
    same = assemble_fmu(tmp_path / "same", tables=_tables(tubekink_fmu, tmp_path), runtime_modules=runtime_modules(),
                        version=md_version(tubekink_fmu))
    assert _guid(same) == _guid(tubekink_fmu)


def md_version(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml")).get("version")


def test_guid_is_checked_at_instantiation(tubekink_unzipped):
    """guard.c refuses a GUID that is not this build's, with a message naming both."""
    from support import FMUInstance

    wrong = "{00000000-1111-2222-3333-444444444444}"
    messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        FMUInstance(tubekink_unzipped, "wrong-guid", guid=wrong, messages=messages)
    assert len(messages) == 1 and messages[0][0] == 3, messages
    assert wrong in messages[0][1] and tubekink_unzipped[0].guid in messages[0][1]
    FMUInstance(tubekink_unzipped, "right-guid").close()


def test_unit_definitions_with_base_units(md_xml):
    units = {u.get("name"): u for u in md_xml.find("UnitDefinitions")}
    expected = {
        "rad": {"rad": "1"},
        "m": {"m": "1"},
        "N": {"kg": "1", "m": "1", "s": "-2"},
        "N.m": {"kg": "1", "m": "2", "s": "-2"},
        "N.m/rad": {"kg": "1", "m": "2", "s": "-2", "rad": "-1"},
        "Pa": {"kg": "1", "m": "-1", "s": "-2"},
        "m3": {"m": "3"},
        "m3/rad": {"m": "3", "rad": "-1"},
        "1": {},
    }
    for name, exps in expected.items():
        base = units[name].find("BaseUnit")
        assert base is not None, name
        assert dict(base.attrib) == exps, name
    deg = units["rad"].find("DisplayUnit")
    assert deg.get("name") == "deg" and float(deg.get("factor")) == pytest.approx(180 / math.pi)


def test_every_real_has_a_unit_and_every_variable_a_description(variables):
    units = {"phi": "rad", "M": "N.m", "Q": "N", "delta": "m", "M_star": "1", "Q_star": "1",
             "dM_dphi": "N.m/rad", "p": "Pa", "R0": "m", "L": "m", "phi_reg": "rad", "V": "m3", "dV_dphi": "m3/rad"}
    assert set(variables) == set(units) | {"partition"}
    for name, sv in variables.items():
        assert len(sv.get("description", "")) > 10, name
        if name == "partition":
            assert sv[0].tag == "Integer" and sv[0].get("unit") is None
        else:
            assert sv[0].tag == "Real" and sv[0].get("unit") == units[name], name


def test_causality_variability_start_min_max(variables):
    for name, start in (("phi", 0.0), ("p", 6900.0)):  # the inputs
        sv = variables[name]
        assert (sv.get("causality"), sv.get("variability")) == ("input", "continuous"), name
        assert float(sv[0].get("start")) == start, name
    phi, p = variables["phi"][0], variables["p"][0]
    assert float(phi.get("min")) == -math.pi / 2 and float(phi.get("max")) == math.pi / 2
    assert p.get("min") is None and float(p.get("max")) == 1e12  # any finite p; above 1e12 fmi2Discard
    for name in OUTPUTS:
        sv = variables[name]
        assert (sv.get("causality"), sv.get("variability"), sv.get("initial")) == ("output", "continuous", "calculated")
        assert sv[0].get("start") is None
    for name in ("delta", "Q", "Q_star", "V"):  # M* > 0 and d delta/d phi > 0 on (0, phi_max]
        assert float(variables[name][0].get("min")) == 0.0
    starts = {"R0": 0.03, "L": 1.38, "partition": 0, "phi_reg": 1e-3}
    for name, start in starts.items():
        sv = variables[name]
        assert (sv.get("causality"), sv.get("variability"), sv.get("initial")) == ("parameter", "fixed", "exact")
        assert float(sv[0].get("start")) == start, name
    part = variables["partition"][0]
    assert (part.get("min"), part.get("max")) == ("0", "2")
    from tubefold.fmu_src.models.TubeKink.variables import by_name  # the declared bounds are the table's

    for name in ("R0", "L", "phi_reg"):
        assert (float(variables[name][0].get("min")), float(variables[name][0].get("max"))) == (
            by_name(name).min, by_name(name).max), name


def test_model_structure(md_xml, variables):
    index = {sv.get("name"): i + 1 for i, sv in enumerate(md_xml.find("ModelVariables"))}
    ms = md_xml.find("ModelStructure")
    outs = {int(u.get("index")): u for u in ms.find("Outputs")}
    assert set(outs) == {index[n] for n in OUTPUTS}
    on_p = {index[n] for n in ("M", "Q", "dM_dphi")}  # M_w = p pi R0^3 / 2; the rest is geometry
    for i, u in outs.items():
        assert u.get("dependencies") == (f"{index['phi']} {index['p']}" if i in on_p else str(index["phi"]))
        assert set(u.get("dependenciesKind").split()) == {"dependent"}
    inits = {int(u.get("index")): u for u in ms.find("InitialUnknowns")}
    assert set(inits) == {index[n] for n in OUTPUTS}
    allowed = {index[n] for n in ("phi", "p") + PARAMETERS}
    for i, u in inits.items():
        deps = [int(d) for d in u.get("dependencies").split()]
        assert deps == sorted(deps) and index["phi"] in deps and set(deps) <= allowed
    assert index["p"] in [int(d) for d in inits[index["M"]].get("dependencies").split()]
    assert index["L"] in [int(d) for d in inits[index["Q"]].get("dependencies").split()]
    # value references are the registration order
    assert [int(sv.get("valueReference")) for sv in md_xml.find("ModelVariables")] == list(range(14))


RUNTIME = {"joint.py": "tubefold/joint.py", "piecewise.py": "tubefold/piecewise.py",
           "validation.py": "tubefold/validation.py", "geometry.py": "tubefold/kink/geometry.py"}


def test_resources_carry_the_runtime_and_one_table_per_partition(tubekink_fmu):
    with zipfile.ZipFile(tubekink_fmu) as z:
        names = set(z.namelist())
        assert z.read("resources/slavemodule.txt").decode().strip() == "tubekink_slave"
    for f in ("resources/tubekink_slave.py", "resources/_tubekink_rt/__init__.py",
              "resources/_tubekink_rt/slave.py", "resources/_tubekink_rt/variables.py",
              *(f"resources/_tubekink_rt/{m}" for m in RUNTIME),
              "binaries/linux64/TubeKink.so", "binaries/linux64/TubeKink_pythonfmu.so",
              "documentation/index.html", "documentation/guard.c", "documentation/licenses/LICENSE.txt",
              "documentation/licenses/pythonfmu-LICENSE.txt"):
        assert f in names, f
    tables = sorted(n for n in names if n.startswith("resources/_tubekink_rt/tables/"))
    assert tables == [f"resources/_tubekink_rt/tables/{p}.npz" for p in ("minimum-energy", "straight", "wrinkled")]
    assert not any("tubefold" in n for n in names)
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    assert not any(n.startswith("sources/") for n in names)  # a binary FMU: guard.c is documentation


def test_runtime_copies_are_the_project_modules(tubekink_fmu):
    root = Path(__file__).resolve().parents[1]
    with zipfile.ZipFile(tubekink_fmu) as z:
        for name, src in RUNTIME.items():
            assert z.read(f"resources/_tubekink_rt/{name}") == (root / src).read_bytes(), name
        assert z.read("resources/_tubekink_rt/slave.py") == (root / "fmu_src/python/slave.py").read_bytes()
        assert z.read("documentation/guard.c") == (root / "fmu_src/python/guard.c").read_bytes()
        assert z.read("documentation/licenses/LICENSE.txt") == (root / "LICENSE").read_bytes()
        assert b"MIT License" in z.read("documentation/licenses/pythonfmu-LICENSE.txt")


def test_runtime_variable_table_is_the_models(tubekink_fmu):
    """The FMU's self-contained copy of the variable table (standard library only) holds
    the model's variables field for field."""
    from tubefold.fmu_src.python.build import slave_variables

    with zipfile.ZipFile(tubekink_fmu) as z:
        text = z.read("resources/_tubekink_rt/variables.py").decode()
    assert "import" not in text.replace("from collections import namedtuple", "")
    space: dict = {}
    exec(compile(text, "variables.py", "exec"), space)  # noqa: S102 - the file the FMU ships
    assert space["PARTITIONS"] == PARTITIONS_BY_CODE and space["HALF_PI"] == math.pi / 2
    got = space["VARIABLES"]
    assert [v.name for v in got] == [v.name for v in slave_variables()]
    for row, v in zip(got, slave_variables()):
        for f in row._fields:
            assert getattr(row, f) == getattr(v, f), (v.name, f)


def test_guard_is_in_front_of_pythonfmus_wrapper(tubekink_fmu, tmp_path):
    """binaries/linux64/TubeKink.so is guard.c, without Python; it loads pythonfmu's
    wrapper, shipped unchanged as TubeKink_pythonfmu.so, and says so when it is missing."""
    from importlib.metadata import distribution  # not `import pythonfmu`: the FMU's copy may be on sys.path

    from support import FMUInstance, unzip_fmu

    with zipfile.ZipFile(tubekink_fmu) as z:
        guard = z.read("binaries/linux64/TubeKink.so")
        wrapper = z.read("binaries/linux64/TubeKink_pythonfmu.so")
    shipped = Path(distribution("pythonfmu").locate_file("pythonfmu/resources/binaries/linux64/libpythonfmu-export.so"))
    assert wrapper == shipped.read_bytes()
    assert b"PyGILState_Ensure" not in guard and b"PyGILState_Ensure" in wrapper
    md, d = unzip_fmu(tubekink_fmu, tmp_path / "no-wrapper")
    (Path(d) / "binaries" / "linux64" / "TubeKink_pythonfmu.so").unlink()
    messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        FMUInstance((md, d), "no-wrapper", messages=messages)
    assert len(messages) == 1 and "TubeKink_pythonfmu.so" in messages[0][1], messages


def test_runs_with_numpy_only(tubekink_fmu, tmp_path):
    """In a fresh process where tubefold, scipy and matplotlib cannot be imported, the
    FMU runs; it loads only the chosen partition's table and imports none of those."""
    script = textwrap.dedent(f"""
        import sys, importlib.abc
        BLOCKED = ("tubefold", "scipy", "matplotlib", "fmu_src")
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError("blocked: " + name)
                return None
        sys.meta_path.insert(0, Block())
        sys.path = [p for p in sys.path if p not in ("", {str(Path(__file__).resolve().parents[1])!r})]
        from fmpy import read_model_description, extract
        from fmpy.fmi2 import FMU2Slave
        md = read_model_description({str(tubekink_fmu)!r})
        d = extract({str(tubekink_fmu)!r}, unzipdir={str(tmp_path / "x")!r})
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="TubeKink", instanceName="iso")
        s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode()
        s.setInteger([10], [2]); s.exitInitializationMode()
        for k in range(100):
            s.setReal([0], [0.015 * k]); s.doStep(0.01 * k, 0.01)
            out = s.getReal([1, 2, 3, 4, 5, 6, 12, 13])
            assert all(v == v for v in out)
        print("M*", out[3])
        s.terminate(); s.freeInstance()
        bad = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
        assert not bad, bad
        slave = sys.modules["_tubekink_rt.slave"]
        print("tables", sorted(k.rsplit("/", 1)[-1] for k in slave._TABLES))
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "tables ['wrinkled.npz']" in res.stdout
    assert float(res.stdout.split("M*")[1].split()[0]) > 2.0  # wrinkled, phi = 1.485
