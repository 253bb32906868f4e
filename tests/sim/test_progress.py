"""Progress reports of the closed-loop engine reach a listener, chunk by chunk, in every mode."""

import pytest

from emcraft.sim.progress import listen, report

from .loops import multirate_loop


@pytest.mark.parametrize("mode", ["stepped", "fused"])
def test_simulate_reports_each_chunk(mode):
    loop = multirate_loop()
    seen = []
    with listen(lambda label, done, total: seen.append((label, done, total))):
        loop.simulate(20.0, mode=mode, chunk=64, x0=[1.0, 0.0], ref=[0.0], seed=1)
    # 400 ticks in chunks of 64: 7 reports, the last one complete
    assert [d for _, d, _ in seen] == [64, 128, 192, 256, 320, 384, 400]
    assert {t for _, _, t in seen} == {400} and {lab for lab, _, _ in seen} == {loop.name}


def test_no_listener_no_report_and_listener_removed():
    seen = []
    with listen(lambda *a: seen.append(a)):
        report("x", 1, 2)
    report("x", 2, 2)
    assert seen == [("x", 1, 2)]
