"""The build steps every FMU of the family shares: its documentation, the packing, the check.

- :func:`documentation`: ``documentation/README.md``, the same as ``index.html`` (the
  entry point FMI names) and ``documentation/licenses/``: the project's license and
  those of what the FMU carries of others;
- :func:`pack`: the files (name -> bytes) into the zip archive, modelDescription.xml
  first, the rest sorted, with fixed time stamps and permissions: the same files give
  the same bytes;
- :func:`validate`: ``fmpy validate`` and the buildDescription.xml schema;
- :func:`finish`: pack into ``DIR/NAME.part``, validate, and only then replace
  ``DIR/NAME``.
"""
from __future__ import annotations

import html
import os
import zipfile
from pathlib import Path
from typing import Mapping

__all__ = ["documentation", "pack", "validate", "finish", "project_license", "files_of", "ZIP_DATE"]

#: Time stamp of every file in an FMU (the zip format cannot go earlier).
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_ROOT = Path(__file__).resolve().parent.parent
LICENSE_NAME = "LICENSE"


def project_license() -> bytes:
    """The project's license text: ``LICENSE`` of the source checkout, else the installed
    distribution's license file.  RuntimeError if neither is found."""
    path = _ROOT / LICENSE_NAME
    if path.is_file():
        return path.read_bytes()
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        dist = distribution("tubefold")
    except PackageNotFoundError:  # pragma: no cover
        dist = None
    for f in (dist.files or []) if dist else []:
        if Path(str(f)).name == LICENSE_NAME:
            return Path(dist.locate_file(f)).read_bytes()
    raise RuntimeError("the project's LICENSE is missing (neither in the source tree nor in the installed "
                       "distribution); the FMUs must carry it")


def documentation(readme: Path | None, title: str, licenses: Mapping[str, bytes]) -> dict[str, bytes]:
    """The documentation files of an FMU (name in the archive -> bytes): the README as
    Markdown and as HTML (``title``: the page's title), the ``licenses`` (file name ->
    text) in ``documentation/licenses/``."""
    files: dict[str, bytes] = {}
    if readme is not None:
        text = Path(readme).read_text(encoding="utf-8")
        files["documentation/README.md"] = text.encode("utf-8")
        files["documentation/index.html"] = (
            f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title></head>"
            f"<body><pre>{html.escape(text)}</pre></body></html>\n").encode("utf-8")
    for name, text in licenses.items():
        files[f"documentation/licenses/{name}"] = text
    return files


def files_of(stage: Path) -> dict[str, bytes]:
    """The files under the folder ``stage`` (name in the archive -> bytes)."""
    stage = Path(stage)
    return {p.relative_to(stage).as_posix(): p.read_bytes() for p in sorted(stage.rglob("*")) if p.is_file()}


def pack(files: Mapping[str, bytes], dest: Path) -> Path:
    """Zip ``files`` (name -> bytes) into ``dest``: modelDescription.xml first, then by
    name, fixed time stamps and permissions."""
    names = sorted(files, key=lambda n: (n != "modelDescription.xml", n))
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        for name in names:
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, files[name])
    return Path(dest)


def validate(fmu: Path) -> list[str]:
    """fmpy's problems with the FMU, and those of sources/buildDescription.xml against its schema."""
    from fmpy.model_description import read_build_description
    from fmpy.validation import validate_fmu

    problems = list(validate_fmu(str(fmu)))
    with zipfile.ZipFile(fmu) as z:
        has_build = "sources/buildDescription.xml" in z.namelist()
    if has_build:
        try:
            read_build_description(str(fmu), validate=True)
        except Exception as exc:
            problems.append(f"sources/buildDescription.xml: {exc}")
    return problems


def finish(files: Mapping[str, bytes], out_dir: Path, name: str) -> Path:
    """Pack ``files`` into ``out_dir/name`` through a ``.part`` file that must validate;
    RuntimeError with fmpy's problems otherwise (nothing is left behind)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target, partial = out_dir / name, out_dir / (name + ".part")
    pack(files, partial)
    problems = validate(partial)
    if problems:
        partial.unlink()
        raise RuntimeError(f"fmpy reports problems in {name}:\n" + "\n".join(problems))
    os.replace(partial, target)
    return target
