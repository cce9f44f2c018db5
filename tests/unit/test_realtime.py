"""The fixed-rate loop and the step timer, driven by a fake clock (no wall clock, no sleep)."""

from __future__ import annotations

import pytest

from velscale.errors import ValidationError
from velscale.realtime import run_fixed_rate, time_interleaved, time_steps


class FakeClock:
    """A clock that only moves when something sleeps, spins or works."""

    def __init__(self, spin_tick: float = 1e-6) -> None:
        self.now = 100.0
        self.spin_tick = spin_tick

    def __call__(self) -> float:
        self.now += self.spin_tick  # every reading costs a little time, so spin loops end
        return self.now

    def sleep(self, s: float) -> None:
        self.now += max(s, 0.0)


def test_fixed_rate_holds_rate_without_overruns() -> None:
    clock = FakeClock()
    seen: list[float] = []

    def step(t: float) -> None:
        seen.append(t)
        clock.now += 1e-3  # 1 ms of work at a 6 ms period

    rep = run_fixed_rate(step, rate=165.0, duration=2.0, clock=clock, sleep=clock.sleep)
    assert rep.steps == int(2.0 * 165.0)
    assert rep.overruns == 0
    assert rep.skipped_ticks == 0
    assert rep.achieved_hz == pytest.approx(165.0, rel=1e-3)
    assert rep.jitter_s < 1e-5
    assert rep.step_mean_s == pytest.approx(1e-3, rel=0.05)
    # the step sees the measured time since start, on the 1/rate grid
    assert seen[10] == pytest.approx(10 / 165.0, abs=1e-5)


def test_fixed_rate_reports_overruns_and_skips_ticks() -> None:
    clock = FakeClock()
    calls = 0

    def step(t: float) -> None:
        nonlocal calls
        calls += 1
        clock.now += 15e-3 if calls % 10 == 0 else 1e-3  # every 10th step takes 2.5 periods

    rep = run_fixed_rate(step, rate=165.0, duration=1.0, clock=clock, sleep=clock.sleep)
    assert rep.overruns >= 10
    assert rep.skipped_ticks >= rep.overruns  # each long step loses at least one tick
    assert not rep.ok
    assert rep.achieved_hz < 165.0


def test_fixed_rate_rejects_bad_rate() -> None:
    with pytest.raises(ValidationError, match=r"rate = -1.0 must be > 0 \(Hz\)"):
        run_fixed_rate(lambda t: None, rate=-1.0, duration=1.0)


def test_time_steps_excludes_between_work() -> None:
    clock = FakeClock(spin_tick=0.0)

    def step(k: int) -> None:
        clock.now += 2e-5 if k % 2 else 4e-5

    def plant(k: int) -> None:
        clock.now += 1.0  # large, and must not be counted

    timing = time_steps(step, 1000, between=plant, warmup=0, clock=clock)
    assert timing.mean_s == pytest.approx(3e-5, rel=1e-6)
    assert timing.std_s == pytest.approx(1e-5, rel=1e-6)
    assert timing.f_hz == pytest.approx(1 / 3e-5, rel=1e-6)
    assert timing.max_s == pytest.approx(4e-5, rel=1e-6)


def test_time_interleaved_takes_turns_and_keeps_indices() -> None:
    clock = FakeClock(spin_tick=0.0)
    order: list[tuple[str, int]] = []

    def make(name: str, cost: float):  # type: ignore[no-untyped-def]
        def step(k: int) -> None:
            order.append((name, k))
            clock.now += cost

        return step, None

    res = time_interleaved({"a": make("a", 1e-5), "b": make("b", 3e-5)}, 6, block=2, clock=clock)
    assert order[:4] == [("a", 0), ("a", 1), ("b", 0), ("b", 1)]
    assert [k for n, k in order if n == "b"] == list(range(6))
    assert res["a"].mean_s == pytest.approx(1e-5)
    assert res["b"].f_hz == pytest.approx(1 / 3e-5)
    with pytest.raises(ValidationError, match="block = 0 must be >= 1"):
        time_interleaved({"a": make("a", 0.0)}, 4, block=0, clock=clock)


@pytest.mark.parametrize("stop_after", [0, 1, 50])
def test_fixed_rate_interrupted_returns_the_statistics_so_far(stop_after: int) -> None:
    """Ctrl-C on ``loop`` kept nothing (issue 12): the partial report comes back, marked."""
    clock = FakeClock()
    calls = 0
    started: list[bool] = []

    def step(t: float) -> None:
        nonlocal calls
        if calls == stop_after:
            raise KeyboardInterrupt  # the signal arrives while step `stop_after` runs
        calls += 1
        clock.now += 1e-3

    rep = run_fixed_rate(step, rate=165.0, duration=2.0, clock=clock, sleep=clock.sleep,
                         on_start=lambda: started.append(True))  # fmt: skip
    assert started == [True]
    assert rep.interrupted
    assert rep.steps == stop_after  # the interrupted step does not count
    if stop_after >= 2:
        assert rep.achieved_hz == pytest.approx(165.0, rel=1e-3)
        assert rep.step_mean_s == pytest.approx(1e-3, rel=0.05)
        assert rep.overruns == 0
    elif stop_after == 0:
        assert rep.achieved_hz != rep.achieved_hz  # NaN: nothing was measured


def test_fixed_rate_not_interrupted_says_so() -> None:
    clock = FakeClock()
    rep = run_fixed_rate(lambda t: None, rate=100.0, duration=0.1, clock=clock, sleep=clock.sleep)
    assert not rep.interrupted
    assert rep.steps == 10
