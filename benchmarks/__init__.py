"""cnc-gym's benchmarks (``python -m cnc_gym.benchmarks.NAME``); results in the checkout's benchmarks/results/."""

if __name__ != "cnc_gym.benchmarks":  # the folder imported by its pre-0.3 top-level name
    from cnc_gym._moved import old_name_error

    raise old_name_error(__name__, "cnc_gym.benchmarks")
