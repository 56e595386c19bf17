"""README's generated tables: the benchmark table from the results files."""

import json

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
