"""Output paths checked before work, and result folders that are written atomically.

An interrupted run (an exception in a writer, or the process killed with SIGKILL
while it writes) must leave the previous results byte for byte, and nothing
half-written under the final name.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from suspension_ocp.exceptions import OutputError
from suspension_ocp.outputs import (
    MARKER,
    atomic_directory,
    check_output_dir,
    check_output_file,
    read_marker,
)

CMD = "suspension-ocp test-writer"


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _previous(folder: Path, command: str = CMD) -> dict[str, bytes]:
    """A folder as a previous run of ``command`` left it."""
    folder.mkdir()
    (folder / "table.csv").write_text("old,1\n")
    (folder / "only_old.txt").write_text("the new run does not write me\n")
    (folder / MARKER).write_text(json.dumps({"written_by": command}))
    return _snapshot(folder)


def _siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir() if p.name != folder.name)


def test_an_exception_while_writing_leaves_the_previous_folder_intact(tmp_path):
    out = tmp_path / "results"
    before = _previous(out)
    with pytest.raises(RuntimeError, match="disk on fire"):
        with atomic_directory(out, command=CMD) as tmp:
            (tmp / "table.csv").write_text("new,2\n")
            (tmp / "fig.png").write_bytes(b"\x89PNG half")
            raise RuntimeError("disk on fire")
    assert _snapshot(out) == before
    assert _siblings(out) == []  # the partial folder is gone too


def test_a_complete_run_replaces_the_folder_as_a_whole(tmp_path):
    out = tmp_path / "results"
    _previous(out)
    with atomic_directory(out, command=CMD) as tmp:
        (tmp / "table.csv").write_text("new,2\n")
        # nothing is under the final name until the end
        assert (out / "table.csv").read_text() == "old,1\n"
    assert sorted(os.listdir(out)) == [MARKER, "table.csv"]
    assert (out / "table.csv").read_text() == "new,2\n"
    assert read_marker(out)["written_by"] == CMD
    assert _siblings(out) == []
    # the folder gets the usual permissions, not mkdtemp's private 0700
    umask = os.umask(0)
    os.umask(umask)
    assert (out.stat().st_mode & 0o777) == (0o777 & ~umask)


def test_folders_another_program_wrote_are_refused_before_any_work(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    with pytest.raises(OutputError, match="another program"):
        check_output_dir("--out", home, command=CMD)
    ran = []
    with pytest.raises(OutputError, match="another program"):
        with atomic_directory(home, command=CMD):
            ran.append(True)
    assert not ran and (home / "thesis.tex").read_text() == "precious"
    other = tmp_path / "other"
    _previous(other, command="suspension-ocp export")
    with pytest.raises(OutputError, match="suspension-ocp export"):
        check_output_dir("--out", other, command=CMD)
    # a folder of another command nested inside would be deleted by the swap
    outer = tmp_path / "outer"
    _previous(outer)
    _previous(outer / "tuning", command="suspension-ocp tune")
    with pytest.raises(OutputError, match="tuning/"):
        check_output_dir("--out", outer, command=CMD)
    # empty folders and missing ones are fine
    (tmp_path / "empty").mkdir()
    assert check_output_dir("--out", tmp_path / "empty", command=CMD).name == "empty"
    assert check_output_dir("--out", tmp_path / "a" / "b", command=CMD).name == "b"


def test_output_files_are_checked_for_their_parent_kind_and_suffix(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="is a file"):
        check_output_file("--plot", tmp_path / "f" / "a.png")
    with pytest.raises(OutputError, match="is a folder"):
        check_output_file("--plot", tmp_path)
    with pytest.raises(OutputError, match=r"must end in \.npz"):
        check_output_file("--save", tmp_path / "out.txt", suffixes=(".npz",))
    with pytest.raises(OutputError, match="path"):
        check_output_file("--save", 42)
    assert check_output_file("--save", tmp_path / "new" / "r.NPZ", suffixes=(".npz",))


WRITER = textwrap.dedent("""
    import sys, time
    from suspension_ocp.outputs import atomic_directory
    with atomic_directory(sys.argv[1], command={cmd!r}) as tmp:
        for i in range(200):
            (tmp / f"file{{i}}.csv").write_text("new\\n" * 1000)
            if i == 3:
                print("writing", flush=True)
            time.sleep(0.01)
""")


def test_a_run_killed_while_writing_leaves_the_previous_folder_intact(tmp_path):
    out = tmp_path / "results"
    before = _previous(out)
    proc = subprocess.Popen([sys.executable, "-c", WRITER.format(cmd=CMD), str(out)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert _snapshot(out) == before
    partial = _siblings(out)
    assert len(partial) == 1 and partial[0].startswith(".results.partial-")
    # the next run into the folder removes the dead run's partial sibling
    with atomic_directory(out, command=CMD) as tmp:
        (tmp / "table.csv").write_text("new,2\n")
    assert _siblings(out) == [] and (out / "table.csv").read_text() == "new,2\n"


def test_a_swap_interrupted_between_its_renames_is_restored(tmp_path):
    """The old folder moved aside by a process that died before moving the new one in."""
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "results"
    aside = tmp_path / f".results.previous-{dead.pid}-abc123"
    aside.mkdir()
    before = _previous(aside / "results")
    check_output_dir("--out", out, command=CMD)  # the final name is missing
    with pytest.raises(RuntimeError):
        with atomic_directory(out, command=CMD):
            # the stale sibling was put back before this run started
            assert _snapshot(out) == before
            raise RuntimeError("stop here")
    assert _snapshot(out) == before and _siblings(out) == []


def test_an_interrupted_study_leaves_the_previous_results(tmp_path, monkeypatch):
    """reproduce: a writer fails after the others wrote; then a complete run replaces."""
    from suspension_ocp.studies import paper

    out = tmp_path / "results"
    before = _previous(out, command=paper.STUDY_WRITER)
    settings = dataclasses.replace(paper.StudySettings(), duration=1.2, controllers=("passive",),
                                   sweep_speeds_kmh=(36.0,))

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(paper, "_write_readme", broken)
    with pytest.raises(OSError, match="No space"):
        paper.run_paper_study(out, settings=settings, progress=False)
    assert _snapshot(out) == before and _siblings(out) == []
    monkeypatch.undo()
    paper.run_paper_study(out, settings=settings, progress=False)
    written = set(os.listdir(out))
    assert {"table5.csv", "README.md", "metrics.json", MARKER} <= written
    assert "only_old.txt" not in written and _siblings(out) == []
