"""README and the docs site: the generated tables (``cnc_gym.benchmarks.readme``) are up to
date, README is short and opens with the two set-up commands, every link resolves, every page
is in the site's nav, the API pages name modules that exist, and the site builds strictly."""

import importlib.util
import json
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

from cnc_gym.benchmarks import readme


def test_benchmark_table_from_the_results(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    (results / "realism.json").write_text(json.dumps({
        "step_cost": {"steel-slot": {"clean_ms": 40.0, "shop_ms": 44.0, "shop_over_clean": 1.1}},
        "life_spread": {"nasa-steel": {"clean": {"median_pair_spread_all_pairs": 0.17},
                                       "shop": {"median_pair_spread_all_pairs": 0.2}}},
        "nasa_repeat_spread": 0.148, "target_shop_over_clean": 1.2}))
    text = readme.table(results)
    assert "steel-slot 44.0 vs 40.0 ms (**1.10×**)" in text and "(met)" in text
    assert text.count("not run yet") == len(readme.ROWS) - 1  # every other results file is missing here
    page = tmp_path / "README.md"
    start, end = readme.MARKERS
    page.write_text(f"# title\n{start}\nold\n{end}\nrest\n")
    assert readme.update(page, results)
    assert "old" not in page.read_text() and "44.0 vs 40.0" in page.read_text() and page.read_text().endswith("rest\n")


def test_published_results_fill_every_row():
    text = readme.table()
    assert "not run yet" not in text and len(text.strip().splitlines()) == len(readme.ROWS) + 2


def test_the_soh_row_says_where_the_lives_came_from():
    def row(recordings, cache="/tmp/lives"):
        tracks = {"clean": {"seeds_completed": [0], "wall_time_s": 60.0},
                  "shop": {"seeds_completed": [0], "wall_time_s": 120.0}}
        if recordings is not None:
            for T, r in zip(tracks.values(), recordings):
                T["recordings"] = {"from_cache": r[0], "recorded": r[1]}
        return readme._soh({"tracks": tracks, "wall_time_s": 180.0, "config": {"cache": cache}})[1]

    assert "cold: every life recorded in the run" in row([(0, 9), (0, 12)])  # a cold run into an empty cache
    assert "recorded lives from the cache" in row([(9, 0), (12, 0)])
    assert "15 of 21 recordings from the cache" in row([(9, 0), (6, 6)])
    assert "recorded lives from the cache" in row(None)  # results from before the count: the option alone
    assert "cold" in row(None, cache=None)


# --------------------------------------------------------------------------- README and the docs site

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: README and every page of the docs site.
PAGES = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
FENCE = re.compile(r"^(```|~~~).*?^\1[ \t]*$", re.S | re.M)
LINK = re.compile(r"!?\[[^\]\n]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _prose(text: str) -> str:
    """``text`` without its fenced code blocks and inline code (whose brackets are not links)."""
    return re.sub(r"`[^`\n]*`", "", FENCE.sub("", text))


def _slugs(path: Path) -> set[str]:
    """The anchors of a page's headings, as Python-Markdown's toc (the site) and GitHub make them."""
    out = set()
    for line in FENCE.sub("", path.read_text()).splitlines():
        if m := re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line):
            title = m.group(1).replace("`", "")
            ascii_ = unicodedata.normalize("NFKD", title).encode("ascii", "ignore").decode()
            out.add(re.sub(r"[-\s]+", "-", re.sub(r"[^\w\s-]", "", ascii_).strip().lower()))
            out.add(re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", title).strip().lower()))
    return out


def test_generated_blocks_are_up_to_date():
    """Every block of ``readme.BLOCKS`` (README's summary, docs/benchmark/results.md's tables,
    docs/model.md's excerpts) is what ``python -m cnc_gym.benchmarks.readme`` writes now."""
    assert readme.stale() == [], "run: python -m cnc_gym.benchmarks.readme"
    assert "not run yet" not in readme.soh_tables() + readme.summary()


def test_readme_is_short_and_opens_with_the_two_set_up_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.encode()) <= 10_000
    first = FENCE.search(text)
    assert first and first.group(0).startswith("```bash\n") and text[:first.start()].strip() == "# cnc-gym"
    demo, tests = first.group(0).splitlines()[1:-1]
    assert demo.startswith("pip install ") and "python -m cnc_gym.demo" in demo
    # .ci/run runs README's first 'pip install ... pytest' line: this block's second line
    assert tests.startswith("pip install ") and "pytest" in tests
    assert re.search(r"^pip install .*pytest.*$", text, re.M).group(0) == tests
    # the whole suite, the slow tests included (pyproject's addopts leave them out by default)
    assert tests.endswith('pytest -q -m ""')


def test_every_link_of_readme_and_the_docs_resolves():
    broken = []
    for page in PAGES:
        for target in LINK.findall(_prose(page.read_text())):
            if re.match(r"[a-z]+:", target):  # http(s), mailto: not checked here
                continue
            path, _, anchor = target.partition("#")
            resolved = (page.parent / path).resolve() if path else page
            if not resolved.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
            elif anchor and resolved.suffix == ".md" and anchor not in _slugs(resolved):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, broken


def test_every_docs_page_is_in_the_site_nav():
    nav = (ROOT / "mkdocs.yml").read_text().split("\nnav:", 1)[1]
    pages = [p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")]
    assert [p for p in pages if p not in nav] == []


def test_the_api_pages_name_modules_that_exist():
    """docs/api/*.md hold the one list of documented module paths (``::: cnc_gym.envs``)."""
    modules = [m for page in sorted((DOCS / "api").glob("*.md"))
               for m in re.findall(r"^::: ([\w.]+)", page.read_text(), re.M)]
    assert "cnc_gym.envs" in modules and len(modules) == len(set(modules))
    assert [m for m in modules if importlib.util.find_spec(m) is None] == []
    from cnc_gym._moved import MOVED_MODULES  # the deprecated pre-0.4 paths would still import
    assert [m for m in modules if m.startswith("cnc_gym.") and m.split(".", 2)[1] in MOVED_MODULES
            and m.count(".") == 1] == []


def test_the_docs_build_strictly(tmp_path):
    """``mkdocs build --strict`` (the docs extra; .ci/run builds the site the same way)."""
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings_handlers.python")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert (tmp_path / "site" / "api" / "envs" / "index.html").exists()
