"""Progress on stderr: a tqdm bar with rate and ETA on a terminal, for phases over the delay only;
nothing on a pipe or with quiet=True."""
from __future__ import annotations

import io

from vsj_cosim.output.progress import Progress


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_a_bar_with_rate_and_eta_on_a_terminal():
    tty = Tty()
    bar = Progress("writing x", total=10, unit="chunk", stream=tty, delay=0.0, mininterval=0.0)
    for _ in range(10):
        bar.advance(detail="row 5")
    bar.done()
    text = tty.getvalue()
    assert "writing x" in text and "\r" in text and "10/10" in text and "chunk/s" in text and "row 5" in text
    tty = Tty()
    with Progress("stepping x", stream=tty, delay=0.0, mininterval=0.0) as frac:
        frac(0.25)
        frac(1.0)
    assert "100%" in tty.getvalue() and "<" in tty.getvalue()  # elapsed<remaining


def test_silent_on_a_pipe_with_quiet_and_for_short_phases():
    pipe, tty_quiet, tty_short = io.StringIO(), Tty(), Tty()
    for stream, kw in ((pipe, {"delay": 0.0}), (tty_quiet, {"delay": 0.0, "quiet": True}), (tty_short, {})):
        with Progress("phase", total=3, stream=stream, **kw) as bar:
            bar.advance()
            bar(1.0)
        assert not bar.shown
    assert pipe.getvalue() == tty_quiet.getvalue() == tty_short.getvalue() == ""
