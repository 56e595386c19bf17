"""The supervised VB regressor (cnc_gym.agents.supervised) on simulated tool lives of one scenario."""

import math

import numpy as np
import pytest

from cnc_gym.machine.features import DEFAULT_LAYOUT

torch = pytest.importorskip("torch")

from cnc_gym.agents.baselines import CUT_TIME_FEATURE, EstimatorContext  # noqa: E402
from cnc_gym.agents.episodes import ToolLife, ToolSet, record_tools  # noqa: E402
from cnc_gym.agents.supervised import SupervisedEstimator, fit  # noqa: E402
from cnc_gym.shop.scenarios import get_scenario  # noqa: E402

SCENARIO = "nasa-steel"
#: 24 whole lives of 8-13 passes at 1 kHz and 3x the wear rate: ~10 s to record (with 12,
#: the held-out error swung from 17 to 32 um between two noise streams of the same
#: distribution; with 24 it was 25.6 and 26.7 um).
N_TOOLS = 24
#: Tool-level split: every third life (ordered by when it ended, i.e. by wear rate) is held
#: out, so the test lives lie inside the training set's range of wear rates.
TEST_EVERY, TEST_OFFSET = 3, 1
#: Held-out VB RMSE must stay below this fraction of the held-out VB std (measured: ~0.30).
RMSE_FRACTION = 0.4
Z_90 = 1.6449


@pytest.fixture(scope="module")
def tools() -> ToolSet:
    return record_tools(SCENARIO, N_TOOLS, seed=0, num_envs=N_TOOLS, wear_scale=1.3, sample_rate=1000.0)


@pytest.fixture(scope="module")
def split(tools):
    test = [t for k, t in enumerate(tools) if k % TEST_EVERY == TEST_OFFSET]
    train = [t for k, t in enumerate(tools) if k % TEST_EVERY != TEST_OFFSET]
    return ToolSet(train), ToolSet(test)


@pytest.fixture(scope="module")
def estimator(split) -> SupervisedEstimator:
    return fit(split[0], seed=0, calibration_tools=2)


@pytest.fixture(scope="module")
def context() -> EstimatorContext:
    return EstimatorContext.from_scenario(get_scenario(SCENARIO))


def _held_out(est: SupervisedEstimator, test: ToolSet):
    """Predicted mean, std and true VB [m] over the post-pass rows of the held-out lives."""
    pairs = [est.predict(t.observations[1:]) for t in test]
    truth = np.concatenate([t.vb[1:] for t in test])
    return np.concatenate([m for m, _ in pairs]), np.concatenate([s for _, s in pairs]), truth


def test_split_is_by_tool(split):
    train, test = split
    assert len(train) == 16 and len(test) == 8
    assert not {id(t) for t in train} & {id(t) for t in test}


def test_held_out_vb_error_well_below_the_training_mean(split, estimator):
    train, test = split
    mean, std, truth = _held_out(estimator, test)
    rmse = float(np.sqrt(np.mean((mean - truth) ** 2)))
    train_mean = np.concatenate([t.vb[1:] for t in train]).mean()
    baseline = float(np.sqrt(np.mean((train_mean - truth) ** 2)))
    print(f"held-out VB RMSE {rmse * 1e6:.2f} um; VB std {truth.std() * 1e6:.1f} um; "
          f"training-mean predictor {baseline * 1e6:.1f} um")
    assert rmse < RMSE_FRACTION * truth.std()
    assert rmse < RMSE_FRACTION * baseline
    # predict() clips the network's VB at 0 and changes nothing else
    raw = np.concatenate([estimator.predict(t.observations[1:], clip=False)[0] for t in test])
    np.testing.assert_array_equal(mean, np.maximum(raw, 0.0))


def test_calibrated_interval_covers_held_out_tools(split, estimator):
    mean, std, truth = _held_out(estimator, split[1])
    assert estimator.variance_scale > 1.0  # the trained variance alone is overconfident
    assert np.all(std > 0)
    coverage = float(np.mean(np.abs(truth - mean) <= Z_90 * std))
    print(f"90 % interval coverage on held-out tools {coverage:.2f}")
    assert coverage >= 0.7


def test_online_interface_matches_batched_prediction(split, estimator, context):
    tool = split[1][0]
    estimator.reset(context)
    first = estimator.estimate()  # before any pass: the new-tool wear of the training set
    assert first.vb == pytest.approx(np.mean([t.vb[0] for t in split[0]]))
    assert math.isnan(first.rul_seconds) and math.isnan(first.rul_passes)
    batched = estimator.predict_vb(tool.observations[1:])
    for k in range(1, tool.passes + 1):
        estimator.update(tool.observations[k])
        est = estimator.estimate()
        assert est.vb >= 0 and est.vb == pytest.approx(batched[k - 1], rel=1e-5, abs=1e-9)
        assert est.soh == pytest.approx(1 - est.vb / context.vb_limit)
        assert -0.2 < est.soh <= 1.0 and 0 < est.soh_std < 0.5
        if k == 1:
            assert math.isnan(est.rul_seconds)  # no trend from one estimate
        elif est.vb < context.vb_limit:
            assert 0 < est.rul_seconds < np.inf and 0 < est.rul_passes < np.inf
    estimator.reset(context)
    assert estimator.estimate().vb == pytest.approx(first.vb)


def test_rul_from_the_vb_trend(split, estimator, context, monkeypatch):
    rate, pass_time = 1e-6, 20.0  # VB = rate * cut time: 1 um/s, passes of 20 s
    monkeypatch.setattr(estimator, "_predict_inputs",
                        lambda x: (rate * x[:, CUT_TIME_FEATURE], np.full(x.shape[0], 1e-6)))
    estimator.reset(context)
    obs = np.array(split[1][0].observations[1], dtype=float)
    for k in range(1, 4):
        obs[CUT_TIME_FEATURE] = k * pass_time
        estimator.update(obs)
    est = estimator.estimate()
    assert est.vb == pytest.approx(rate * 3 * pass_time)
    assert est.rul_seconds == pytest.approx((context.vb_limit - est.vb) / rate)
    assert est.rul_passes == pytest.approx(est.rul_seconds / pass_time)
    monkeypatch.setattr(estimator, "_predict_inputs",
                        lambda x: (np.full(x.shape[0], 5e-5), np.full(x.shape[0], 1e-6)))
    estimator.reset(context)
    for k in range(1, 4):
        obs[CUT_TIME_FEATURE] = k * pass_time
        estimator.update(obs)
    assert estimator.estimate().rul_seconds == np.inf  # a flat trend: no end of life in sight
    estimator.reset(context)
    for _ in range(3):  # no cut time between the estimates: no trend
        estimator.update(obs)
    assert math.isnan(estimator.estimate().rul_seconds)


def test_save_load_round_trip_is_exact(split, estimator, tmp_path):
    obs = np.concatenate([t.observations[1:] for t in split[1]])
    path = estimator.save(tmp_path / "models" / "supervised.pt")
    assert sorted(p.name for p in path.parent.iterdir()) == ["supervised.pt"]  # no temporary file left
    loaded = SupervisedEstimator.load(path)
    for a, b in zip(estimator.predict(obs), loaded.predict(obs)):
        assert np.array_equal(a, b)
    assert loaded.config == estimator.config and loaded.variance_scale == estimator.variance_scale
    raw = torch.load(path, weights_only=True)  # plain types and tensors only
    assert raw["config"]["hidden"] == [64, 64]


def test_history_and_first_pass_round_trip(split, tmp_path, context):
    est = fit(split[0], seed=3, epochs=20, hidden=(16,), history=2, first_pass=True)
    assert est.config.n_inputs == 4 * DEFAULT_LAYOUT.size
    tool = split[1][1]
    loaded = SupervisedEstimator.load(est.save(tmp_path / "h.pt"))
    assert np.array_equal(est.predict_vb(tool.observations[1:]), loaded.predict_vb(tool.observations[1:]))
    loaded.reset(context)
    for k in range(1, tool.passes + 1):
        loaded.update(tool.observations[k])
    assert loaded.estimate().vb == pytest.approx(est.predict_vb(tool.observations[1:])[-1], rel=1e-5, abs=1e-9)


@pytest.mark.slow
def test_same_seed_same_network_and_rng_left_alone(split):
    obs = split[1][0].observations[1:]
    state, threads = torch.get_rng_state(), torch.get_num_threads()
    a = fit(split[0], seed=7, epochs=15, batch_size=16)
    assert torch.equal(torch.get_rng_state(), state) and torch.get_num_threads() == threads
    b = fit(split[0], seed=7, epochs=15, batch_size=16)
    c = fit(split[0], seed=8, epochs=15, batch_size=16)
    assert np.array_equal(a.predict_vb(obs), b.predict_vb(obs))
    assert not np.array_equal(a.predict_vb(obs), c.predict_vb(obs))


def test_constant_features_are_ignored(split, estimator):
    inv = estimator.standardiser.inv_scale
    assert np.all(inv[15:19] == 0)  # commanded speed, feed, depth, material id: one scenario
    assert np.all(np.isfinite(inv)) and inv[0] > 0 and inv[CUT_TIME_FEATURE] > 0
    obs = np.array(split[1][0].observations[1:], dtype=float)
    other = obs.copy()
    other[:, 18] += 3  # another material id: unseen, so it changes nothing
    assert np.array_equal(estimator.predict_vb(obs), estimator.predict_vb(other))


def _life(passes: int) -> ToolLife:
    obs = np.ones((passes + 1, DEFAULT_LAYOUT.size), np.float32)
    vb = np.linspace(1e-5, 1e-4, passes + 1)
    return ToolLife(SCENARIO, obs, vb, 1 - vb / 3e-4, 3e-4, 1.0)


@pytest.mark.parametrize("kwargs, field", [
    ({"epochs": 0}, "epochs"), ({"epochs": -3}, "epochs"), ({"epochs": 2.5}, "epochs"),
    ({"hidden": ()}, "hidden"), ({"hidden": (64, 0)}, "hidden"), ({"hidden": "64"}, "hidden"), ({"hidden": 64}, "hidden"),
    ({"lr": 0.0}, "lr"), ({"lr": float("nan")}, "lr"), ({"weight_decay": -1.0}, "weight_decay"),
    ({"history": -1}, "history"), ({"batch_size": 0}, "batch_size"), ({"seed": -1}, "seed"),
    ({"first_pass": "yes"}, "first_pass"), ({"calibration_tools": 2}, "calibration_tools"),
])
def test_fit_errors_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        fit([_life(3), _life(4)], **kwargs)


def test_fit_rejects_empty_sets():
    with pytest.raises(ValueError, match="tools"):
        fit([])
    with pytest.raises(ValueError, match="T >= 1 passes"):  # a life without a pass is refused when built
        fit(ToolSet([_life(0)]))
    bad = ToolLife(SCENARIO, np.ones((4, 19), np.float32), np.zeros(4), np.ones(4), 3e-4, 1.0)
    with pytest.raises(ValueError, match=r"observations must have shape .*\(4, 19\)"):
        fit([bad])


def test_estimator_errors(split, estimator, context, tmp_path):
    fresh = SupervisedEstimator(estimator.network, estimator.standardiser, 0.0, 1.0, 1.0, 0.0, 0.0, estimator.config)
    with pytest.raises(RuntimeError, match="reset"):
        fresh.update(np.zeros(DEFAULT_LAYOUT.size))
    estimator.reset(context)
    with pytest.raises(ValueError, match=rf"context layout's {DEFAULT_LAYOUT.size} features, got shape \(19,\)"):
        estimator.update(np.zeros(19))
    with pytest.raises(ValueError, match="observation must be finite"):
        estimator.update(np.full(DEFAULT_LAYOUT.size, np.nan))
    with pytest.raises(ValueError, match=r"observations must have shape .*\(5, 19\)"):
        estimator.predict_vb(np.zeros((5, 19)))
    not_a_model = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, not_a_model)
    with pytest.raises(ValueError, match="not a saved SupervisedEstimator"):
        SupervisedEstimator.load(not_a_model)


def test_the_benchmark_s_trainable_is_the_module_fit(split, context):
    """``SupervisedEstimator.untrained(...).fit(training_lives, FitContext(seed=...))`` (the
    benchmark's ``Trainable``) trains exactly as ``fit(training_lives, seed=...)``; untrained,
    it refuses to estimate."""
    from cnc_gym.agents.protocols import FitContext, Trainable

    est = SupervisedEstimator.untrained(epochs=3)
    assert isinstance(est, Trainable)
    with pytest.raises(RuntimeError, match="untrained"):
        est.reset(context)
    est.fit(split[0], FitContext({SCENARIO: context}, seed=1))
    reference = fit(split[0], seed=1, epochs=3)
    rows = split[1][0].observations[1:]
    np.testing.assert_array_equal(est.predict(rows)[0], reference.predict(rows)[0])
