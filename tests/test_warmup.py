"""The kernel compiles before a progress bar starts, and says so only when it takes long."""

from __future__ import annotations

import io
import time

from rov_gym import warmup


def test_a_slow_compilation_is_announced_and_a_cached_one_is_silent(monkeypatch):
    monkeypatch.setattr(warmup, "NOTICE_AFTER_S", 0.05)
    monkeypatch.setattr(warmup, "compile_kernels", lambda: time.sleep(0.3) or 0.3)
    out = io.StringIO()
    assert warmup.compile_with_notice(out) == 0.3
    text = out.getvalue()
    assert "compiling the simulation kernel" in text and "progress bar starts after it" in text
    assert "compiled in 0 s" in text
    monkeypatch.setattr(warmup, "compile_kernels", lambda: 0.001)
    quiet = io.StringIO()
    warmup.compile_with_notice(quiet)
    time.sleep(0.1)  # past the notice's delay: it was cancelled
    assert quiet.getvalue() == ""


def test_compile_kernels_runs_every_env_path_the_leaderboard_uses():
    from rov_gym import kernel

    assert warmup.compile_kernels() > 0
    # the dispatchers the single and the batched env call have machine code now
    for f in (kernel.advance, kernel.fresh_resets, kernel.reset_observe):
        assert f.signatures, f
