"""How much of LinuxCNC's milling sample programs the G-code reader reads (issue 28).

    python -m cnc_gym.benchmarks.gcode_corpus --dir /work/scratch/linuxcnc [--parser cnc_gym.shop.gcode]
        [--baseline before.json] [--out benchmarks/results/gcode_corpus.json]

Parses every ``*.ngc`` / ``*.nc`` under ``--dir`` with ``parse`` of ``--parser`` (a module
name or a .py file: the reader at another commit measures the before) and counts the programs
parsed, refused (``ValueError``, grouped by the first refusal's reason: the message without
its line number, quoted text and numbers) and crashed (any other exception: the reader's bug).
The milling set leaves out lathe programs: ``lathe`` in the path, or a lathe code (G7, G8
diameter / radius mode, G70-G72 and G76 cycles) outside comments. Every T number a file
names is mapped to the catalogue's ``carbide-4f-d10``. The programs themselves (GPL, LinuxCNC's
``nc_files`` and sample configurations) are not part of cnc-gym; results -> ``--out``, written
atomically, with ``--baseline``'s counts as ``before``.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import re
import sys
import time
from collections import Counter
from pathlib import Path

from cnc_gym.benchmarks._io import RESULTS_DIR, machine_info, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser

SUFFIXES = (".ngc", ".nc")
#: The published corpus (docs/gcode.md): LinuxCNC's ``nc_files`` as Debian 12's
#: ``linuxcnc-uspace`` 2.9.0~pre1+git20230208.f1270d6ed7 installs them (/usr/share/linuxcnc/ncfiles)
#: and, from the LinuxCNC/linuxcnc repository, ``nc_files`` programs the package lacks.
CORPUS = "LinuxCNC nc_files (linuxcnc-uspace 2.9.0~pre1 + repository-only programs)"
TOOL = "carbide-4f-d10"
_COMMENT = re.compile(r"\([^)]*\)|;.*$", re.MULTILINE)
_LATHE = re.compile(r"(?i)(?<![a-z])g\s*0*(?:70|71|72|76|7|8)(?![\d.])")
_T_WORD = re.compile(r"(?i)(?<![a-z])t\s*(\d+)")


def is_lathe(path: Path, text: str) -> bool:
    """A lathe program: ``lathe`` in its path or a lathe code outside comments."""
    return "lathe" in str(path).lower() or _LATHE.search(_COMMENT.sub("", text)) is not None


def reason(message: str) -> str:
    """A refusal's reason: the message without its line prefix, quoted text and numbers."""
    text = re.sub(r"^line \d+( \(N[\d.]+\))?: ", "", message)
    text = re.split(r" \((?:supported:|docs/gcode\.md)", text)[0]  # the list of what is read
    text = re.sub(r"'[^']*'", "'...'", text)
    text = re.sub(r"(?<![A-Za-z])([A-FH-LN-Z])[-+]?(\d+\.?\d*|\.\d+)", r"\1#", text)  # a word's number; G/M codes stay
    return re.sub(r"(?<![A-Za-z#\d.])[-+]?(\d+\.?\d*|\.\d+)(?![\d])", "#", text)


def folder(path: Path) -> str:
    """The repository folder of a saved program: its name's part before the last ``__``
    (the programs are saved as their repository path with ``/`` replaced by ``__``)."""
    return path.name.rsplit("__", 1)[0] if "__" in path.name else "."


def load_parser(name: str):
    """``parse`` of module ``name`` (dotted) or of the file ``name`` (.py)."""
    if name.endswith(".py"):
        spec = importlib.util.spec_from_file_location("gcode_under_test", name)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses look their module up
        spec.loader.exec_module(module)
        return module.parse
    return importlib.import_module(name).parse


def run(directory: Path, parse) -> dict:
    files = sorted(p for p in Path(directory).rglob("*") if p.suffix.lower() in SUFFIXES and p.is_file())
    parsed, refused, crashed, skipped = [], Counter(), [], []
    examples: dict[str, str] = {}
    start = time.perf_counter()
    for path in files:
        text = path.read_text(errors="replace")
        if is_lathe(path, text):
            skipped.append(path.name)
            continue
        tools = {int(t): TOOL for t in _T_WORD.findall(_COMMENT.sub("", text))}
        try:
            parse(path, tools=tools)
        except ValueError as err:
            key = reason(str(err))
            refused[key] += 1
            examples.setdefault(key, path.name)
        except Exception as err:  # noqa: BLE001 -- a crash is what this counts
            crashed.append({"file": path.name, "error": f"{type(err).__name__}: {err}"})
        else:
            parsed.append(path.name)
    milling = len(files) - len(skipped)
    folders: dict[str, dict] = {}
    for path in files:
        if path.name in skipped:
            continue
        row = folders.setdefault(folder(path), {"milling": 0, "parsed": 0})
        row["milling"] += 1
        row["parsed"] += path.name in parsed
    return {
        "files": len(files), "lathe_skipped": len(skipped), "milling": milling, "parsed": len(parsed),
        "parsed_share": len(parsed) / milling if milling else 0.0, "refused": sum(refused.values()),
        "crashed": len(crashed), "seconds": time.perf_counter() - start,
        "refusals": [{"reason": k, "programs": n, "example": examples[k]} for k, n in refused.most_common()],
        "crashes": crashed, "parsed_files": parsed, "by_folder": dict(sorted(folders.items())),
    }


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--dir", type=Path, required=True, help="folder of the sample programs (not shipped)")
    parser.add_argument("--parser", default="cnc_gym.shop.gcode", help="module or .py file whose parse() is measured")
    parser.add_argument("--baseline", type=Path, default=None, help="an earlier run's JSON: its counts as 'before'")
    parser.add_argument("--out", type=Path, default=RESULTS_DIR / "gcode_corpus.json")
    args = parser.parse_args(argv)
    if not args.dir.is_dir():
        parser.error(f"--dir {args.dir} is not a folder")
    result = run(args.dir, load_parser(args.parser))
    payload = {"benchmark": "gcode_corpus", "parser": args.parser, "corpus": CORPUS, **result}
    if args.baseline is not None:
        before = json.loads(args.baseline.read_text())
        payload["before"] = {k: before[k] for k in ("parser", "milling", "parsed", "parsed_share", "refused", "crashed")}
        payload["before"]["top_refusals"] = before["refusals"][:10]
    payload["machine"] = machine_info()
    write_json(args.out.name, payload, args.out.parent)
    print(f"{result['milling']} milling programs ({result['lathe_skipped']} lathe skipped): {result['parsed']} parsed "
          f"({100 * result['parsed_share']:.1f} %), {result['refused']} refused, {result['crashed']} crashed")
    for row in result["refusals"][:12]:
        print(f"  {row['programs']:4d}  {row['reason'][:110]}")
    for name, row in result["by_folder"].items():
        print(f"  {name:40s} {row['parsed']:3d} / {row['milling']:3d} parsed")
    for row in result["crashes"][:10]:
        print(f"  CRASH {row['file']}: {row['error'][:150]}")
    return payload


if __name__ == "__main__":
    main()
