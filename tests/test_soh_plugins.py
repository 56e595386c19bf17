"""Anyone's method in the SOH benchmark: a plug-in from outside the repository through the
documented command, the Python call, and --compare's provenance check."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cnc_gym.benchmarks import soh, soh_methods

PLUGIN = textwrap.dedent('''
    """A user's estimator, outside the repository: the nominal prior, 10 % pessimistic."""
    from cnc_gym.agents.baselines import Estimate, TaylorPrior


    class Pessimist:
        def reset(self, context, first_observation=None):
            self.prior = TaylorPrior()
            self.prior.reset(context)
            self.limit = context.vb_limit

        def update(self, observation):
            self.prior.update(observation)

        def estimate(self):
            e = self.prior.estimate()
            vb = 1.1 * e.vb
            return Estimate(1 - vb / self.limit, e.soh_std, vb, e.rul_passes / 1.1, e.rul_seconds / 1.1)


    def make():
        return Pessimist()
''')


@pytest.fixture(scope="module")
def plugin_run(tmp_path_factory):
    """``cnc-gym benchmark --quick --seeds 1 --method mine=my_method:make --methods mine`` run
    in a folder outside the repository (the module lives only there)."""
    work = tmp_path_factory.mktemp("user")
    (work / "my_method.py").write_text(PLUGIN)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    cmd = [sys.executable, "-c", "import sys; from cnc_gym.cli import main; sys.exit(main(sys.argv[1:]))",
           "benchmark", "--quick", "--seeds", "1", "--method", "mine=my_method:make", "--methods", "mine",
           "--no-progress"]
    done = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=1500)
    assert done.returncode == 0, done.stderr[-3000:]
    return work, json.loads((work / "cnc-gym-benchmark" / "soh.json").read_text()), done.stdout


@pytest.mark.slow
def test_a_plugin_from_outside_the_repo_gets_its_full_row(plugin_run):
    work, results, stdout = plugin_run
    assert (work / "cnc-gym-benchmark" / "soh.md").is_file()  # the default --out of a user's run, not the results
    for name, T in results["tracks"].items():
        for sc in T["splits"]["train_scenarios"] + T["splits"]["held_out_scenarios"]:
            cell = T["estimation"]["mine"][sc]
            for key in soh.TOOL_METRICS:
                assert cell[key] is not None and cell[key]["n"] == T["test_tools_per_scenario"], (name, sc, key)
            # 10 % above the prior everywhere: its error exceeds the prior's on every tool of steel-slot
            prior = T["estimation"]["taylor_prior"][sc]["vb_rmse_um"]["mean"]
            assert cell["vb_rmse_um"]["mean"] != pytest.approx(prior)
            # its comparisons are computed from its own RMSE like the shipped methods'
            mine, ekf = cell["vb_rmse_um"]["mean"], T["estimation"]["ekf"][sc]["vb_rmse_um"]["mean"]
            clairvoyant = T["estimation"]["clairvoyant"][sc]["vb_rmse_um"]["mean"]
            assert cell["gap_closed"]["mean"] == pytest.approx((prior - mine) / (prior - clairvoyant), rel=1e-9)
            assert cell["vs_ekf"]["difference"]["mean"] == pytest.approx(mine - ekf, rel=1e-9, abs=1e-12)
            assert cell["vs_taylor_prior"]["difference"]["mean"] == pytest.approx(mine - prior, rel=1e-9, abs=1e-12)
            shifts = T["maintenance"]
            assert shifts["threshold_mine"][sc]["cost_over_oracle"]["mean"] == pytest.approx(
                shifts["threshold_mine"][sc]["cost"]["mean"] / shifts["oracle"][sc]["cost"]["mean"], rel=1e-9)
        assert set(T["estimation"]) == {"taylor_prior", "clairvoyant", "ekf", "mine"}
    assert results["config"]["plugins"] == [["mine", "my_method:make"]]
    assert "| mine |" in (work / "cnc-gym-benchmark" / "soh.md").read_text() and "mine" in stdout


@pytest.mark.slow
def test_compare_merges_the_same_lives_and_refuses_others(plugin_run, tmp_path):
    work, results, _ = plugin_run
    other = json.loads(json.dumps(results))
    for T in other["tracks"].values():  # another run on the same lives: a second user's method
        for table in ("per_tool", "per_shift"):
            T[table] = {("theirs" if k == "mine" else ("threshold_theirs" if k == "threshold_mine" else k)): v
                        for k, v in T[table].items()}
    merged = soh.compare([results, other], ["a.json", "b.json"])
    for T in merged["tracks"].values():
        assert {"mine", "theirs", "ekf"} <= set(T["estimation"])
        assert T["estimation"]["theirs"] == T["estimation"]["mine"]  # recomputed from the same per-tool values
    changed = json.loads(json.dumps(results))
    changed["provenance"]["lives_hash"]["shop"] = "0" * 64
    with pytest.raises(ValueError, match="lives_hash"):
        soh.compare([results, changed], ["a.json", "b.json"])
    changed = json.loads(json.dumps(results))
    changed["provenance"]["tracks_hash"]["clean"] = "f" * 64
    with pytest.raises(ValueError, match="tracks_hash of track 'clean'"):
        soh.compare([results, changed], ["a.json", "b.json"])
    changed = json.loads(json.dumps(results))
    changed["provenance"]["code_hash"] = "e" * 64
    with pytest.raises(ValueError, match="code_hash"):
        soh.compare([results, changed], ["a.json", "b.json"])
    changed = json.loads(json.dumps(other))
    changed["tracks"]["shop"]["per_tool"]["ekf"]["steel-slot"]["vb_rmse_um"][0] += 1.0
    with pytest.raises(ValueError, match="'ekf' of track 'shop' was scored differently"):
        soh.compare([results, changed], ["a.json", "b.json"])
    one = json.loads(json.dumps(other))  # a one-track run beside the two-track one: compared on shop
    one["tracks"] = {"shop": one["tracks"]["shop"]}
    assert set(soh.compare([results, one], ["a.json", "b.json"])["tracks"]) == {"shop"}
    (tmp_path / "a.json").write_text(json.dumps(results))
    changed = json.loads(json.dumps(results))
    changed["provenance"]["lives_hash"]["shop"] = "0" * 64
    (tmp_path / "b.json").write_text(json.dumps(changed))
    from cnc_gym import cli

    with pytest.raises(SystemExit):  # the command refuses it, naming the field
        cli.main(["benchmark", "--compare", str(tmp_path / "a.json"), str(tmp_path / "b.json"),
                  "--out", str(tmp_path / "merged")])


def test_method_specs_are_checked_and_the_published_results_are_protected(tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="NAME=package.module:factory"):
        soh_methods.parse("mine")
    with pytest.raises(ValueError, match="reference"):
        soh_methods.parse("ekf=x.y:z")
    with pytest.raises(ValueError, match="cannot import module 'no_such_module'"):
        soh_methods.load_target("no_such_module:make")
    with pytest.raises(ValueError, match="unknown|must be among"):
        soh.BenchmarkConfig(methods=("ekf", "magic"))
    from cnc_gym import cli

    monkeypatch.setattr(soh, "run", lambda *a, **k: pytest.fail("must not run"))
    with pytest.raises(SystemExit):  # a quick run may not overwrite the published results
        cli.main(["benchmark", "--quick", "--out", str(soh.RESULTS_DIR), "--no-progress"])
    monkeypatch.chdir(tmp_path)
    (tmp_path / "broken.py").write_text("def make():\n    return object()\n")
    config = soh.BenchmarkConfig(plugins=(("broken", "broken:make"),), methods=("broken",))
    with pytest.raises(TypeError, match="neither an estimator"):
        soh_methods.kind("broken", soh_methods.build("broken", config.known_methods()))


def test_entry_points_name_installed_methods(monkeypatch):
    from importlib import metadata

    ep = metadata.EntryPoint("fromapkg", "cnc_gym.agents.baselines:TaylorPrior", soh_methods.ENTRY_POINTS)
    monkeypatch.setattr(soh_methods.metadata, "entry_points", lambda group: [ep] if group == ep.group else [])
    known = soh_methods.factories()
    assert soh_methods.kind("fromapkg", soh_methods.build("fromapkg", known)) == "estimator"
    assert soh.BenchmarkConfig(methods=("fromapkg",)).run_methods == ("taylor_prior", "clairvoyant", "ekf", "fromapkg")


def test_the_python_call_builds_the_command_s_configuration(monkeypatch, tmp_path):
    seen = {}

    def fake_run(config, progress=True, **where):
        seen["config"] = config
        return {"config": {}, "tracks": {}, "wall_time_s": 0.0, "targets": {}}

    monkeypatch.setattr(soh, "run", fake_run)
    (tmp_path / "my_method.py").write_text(PLUGIN)
    monkeypatch.chdir(tmp_path)
    soh.benchmark(methods=("ekf_v1",), plugins={"mine": "my_method:make"}, quick=True, seeds=1, out=tmp_path / "o")
    config = seen["config"]
    assert config.methods == ("ekf_v1", "mine") and config.plugins == (("mine", "my_method:make"),)
    assert (config.seeds, config.train_tools) == (1, soh.QUICK.train_tools)
    assert config.run_methods == ("taylor_prior", "clairvoyant", "ekf", "ekf_v1", "mine")
    assert (tmp_path / "o" / "soh.json").is_file()
