"""The soak in CI: bench/soak.py's own run (a real ``swarmlab serve``, 30
sessions of 50 robots, 30 viewer clients through the relay, REST polling and
PATCHes) for 60 seconds, 20 of them warm-up. Zero errors (no non-2xx, no
exception, no websocket drop, no traceback in the server's log, SIGTERM exits
0), frames for every viewer, and bounded memory.

The memory bound: over the 40 measured seconds the server's RSS grew 0.63% and
1.04% in two runs on this machine (see /work/notes/issue-11-soak.md); 5% leaves
room for a loaded CI machine, and a leak of the kind this guards against (a
buffer that grows with every frame or request: at 30 Hz x 30 viewers, 1 kB a
frame is 36 MB in 40 s, ~20% of the ~185 MB server) would cross it. The 10%
target of the issue is for the 10-minute run after a 60 s warm-up.
"""

from __future__ import annotations

import pytest

from bench.soak import SoakConfig, run_soak, table

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("soak")]

MAX_GROWTH_PCT = 5.0


def test_a_one_minute_soak_has_no_errors_frames_for_every_viewer_and_bounded_memory():
    cfg = SoakConfig(minutes=1.0, warmup_s=20.0, max_growth=MAX_GROWTH_PCT)
    fig = run_soak(cfg, log=lambda *_: None)
    report = table(fig)
    print(report)  # the figures, with pytest -s
    assert fig["errors"] == 0, report
    viewers = fig["viewers"]
    assert viewers["clients"] == cfg.sessions and viewers["with_frames"] == cfg.sessions, report
    assert all(c["measured_bytes"] > 0 for c in viewers["per_client"].values()), report
    assert fig["steps_per_s"]["sessions"] == cfg.sessions, "every session was polled and stepped"
    assert fig["sigterm"]["exit_code"] == 0, report
    assert fig["rss_mib"]["growth_pct"] is not None and fig["rss_mib"]["growth_pct"] < MAX_GROWTH_PCT, report
