"""Tests of progress.py: what the one progress reporter writes, on and off a terminal."""

from __future__ import annotations

import io

import pytest

from suspension_ocp.exceptions import SuspensionOCPError
from suspension_ocp.progress import Progress


class _Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def test_non_tty_writes_one_line_per_step_with_done_and_total():
    out = io.StringIO()
    bar = Progress("pareto", 4, stream=out, width=8)
    for i in range(4):
        bar.advance(f"point {i}")
    lines = out.getvalue().splitlines()
    assert lines == [
        "pareto [##......] 1/4 point 0",
        "pareto [####....] 2/4 point 1",
        "pareto [######..] 3/4 point 2",
        "pareto [########] 4/4 point 3",
    ]
    assert "\r" not in out.getvalue()
    assert bar.done == 4


def test_terminal_redraws_in_place_and_ends_the_line_when_done():
    out = _Terminal()
    bar = Progress("batch", 3, stream=out, width=3)
    bar.advance("a")
    bar.advance("b")
    text = out.getvalue()
    assert text.count("\r") == 2 and "\n" not in text  # one line, redrawn
    assert text.rsplit("\r", 1)[1].rstrip() == "batch [##.] 2/3 b"
    bar.advance("c")
    assert out.getvalue().endswith("\n") and out.getvalue().count("\n") == 1
    assert out.getvalue().rsplit("\r", 1)[1].rstrip() == "batch [###] 3/3 c"


def test_note_is_a_line_of_its_own_after_an_open_bar():
    out = _Terminal()
    with Progress("study", 2, stream=out, width=2) as bar:
        bar.advance("first")
        bar.note("halfway")
    # the open bar is ended before the note; the note itself is one line
    assert out.getvalue().endswith("\nstudy: halfway\n")
    plain = io.StringIO()
    Progress("study", stream=plain).note("passive on bump ...")
    assert plain.getvalue() == "study: passive on bump ...\n"


def test_close_ends_a_bar_that_stopped_early():
    out = _Terminal()
    bar = Progress("pareto", 5, stream=out)
    bar.advance()
    bar.close()
    assert out.getvalue().endswith("\n") and out.getvalue().count("\n") == 1
    bar.close()  # nothing left to end
    assert out.getvalue().count("\n") == 1


def test_unknown_total_counts_without_a_bar():
    out = io.StringIO()
    bar = Progress("search", stream=out)
    bar.advance("x")
    bar.advance("y", steps=2)
    assert out.getvalue().splitlines() == ["search 1 x", "search 3 y"]


def test_disabled_writes_nothing_but_still_counts(capsys):
    out = io.StringIO()
    bar = Progress("pareto", 2, enabled=False, stream=out)
    bar.advance("a")
    bar.note("b")
    bar.advance("c")
    bar.close()
    assert out.getvalue() == "" and bar.done == 2
    Progress("batch", 1, enabled=False).advance("d")  # default stream: stderr
    assert capsys.readouterr().err == ""


def test_default_stream_is_the_current_stderr(capsys):
    Progress("batch", 1).advance("only")
    assert capsys.readouterr().err == "batch [########################] 1/1 only\n"


def test_bad_arguments_raise_typed_errors():
    with pytest.raises(SuspensionOCPError, match="total"):
        Progress("x", -1)
    with pytest.raises(SuspensionOCPError, match="total"):
        Progress("x", 2.5)  # type: ignore[arg-type]
    with pytest.raises(SuspensionOCPError, match="width"):
        Progress("x", 2, width=0)
    with pytest.raises(SuspensionOCPError, match="label"):
        Progress(3)  # type: ignore[arg-type]
    bar = Progress("x", 1, stream=io.StringIO())
    bar.advance()
    with pytest.raises(SuspensionOCPError, match="total is 1"):
        bar.advance()
    with pytest.raises(SuspensionOCPError, match="steps"):
        Progress("x", stream=io.StringIO()).advance(steps=0)
