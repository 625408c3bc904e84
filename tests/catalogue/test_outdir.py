"""Catalogue (issue 9): output folders, as ``flexfmu simulate`` and ``flexfmu run`` prepare them.

Each case builds a folder state, enters :func:`flexfmu.outdir.prepare_output`
and asserts the outcome class: "legal" (the run may write; what was deleted,
what the manifest says) or "a clear error naming the folder" (an OutputError,
a ConfigError, whose message names the path and the reason, raised before the
block runs, i.e. before any work).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from flexfmu.config import ConfigError
from flexfmu.outdir import LOCK, MANIFEST, OutputError, prepare_output


def _manifest(d):
    return json.loads((d / MANIFEST).read_text())


def _previous_run(d, kind="simulate", files=("results.csv", "simulate.json")):
    """A folder as a finished run leaves it."""
    with prepare_output(d, kind=kind, command="flexfmu earlier") as out:
        for f in files:
            out.record(f).write_text("old\n")


# --------------------------------------------------------------------------- refused before any work
# (id, setup(tmp_path) -> out_dir, prepare_output keywords, fragments of the message)
def _file_in_the_way(tmp):
    (tmp / "afile").write_text("x")
    return tmp / "afile"


def _file_above(tmp):
    (tmp / "afile").write_text("x")
    return tmp / "afile" / "x" / "y"


def _dangling_link(tmp):
    os.symlink(tmp / "nowhere", tmp / "link")
    return tmp / "link"


def _previous(tmp):
    _previous_run(tmp / "o")
    return tmp / "o"


def _previous_other_kind(tmp):
    _previous_run(tmp / "o", kind="run", files=("results.csv", "summary.json", "tips.png"))
    return tmp / "o"


def _user_files(tmp):
    (tmp / "o").mkdir()
    (tmp / "o" / "notes.txt").write_text("mine")
    return tmp / "o"


def _user_file_beside_a_run(tmp):
    _previous_run(tmp / "o")
    (tmp / "o" / "notes.txt").write_text("mine")
    return tmp / "o"


def _subfolder_beside_a_run(tmp):
    _previous_run(tmp / "o")
    (tmp / "o" / "plots").mkdir()
    return tmp / "o"


def _listed_name_is_a_folder(tmp):
    _previous_run(tmp / "o", files=("results.csv",))
    (tmp / "o" / "results.csv").unlink()
    (tmp / "o" / "results.csv").mkdir()                       # a folder where the manifest lists a file
    return tmp / "o"


def _many_files(tmp):
    (tmp / "o").mkdir()
    for i in range(9):
        (tmp / "o" / f"f{i}.dat").write_text("")
    return tmp / "o"


REFUSED = [
    ("a-file-in-the-way", _file_in_the_way, {}, ["afile exists and is not a folder"]),
    ("a-file-above", _file_above, {}, ["afile exists and is not a folder", "x/y"]),
    ("a-dangling-symlink", _dangling_link, {}, ["link exists and is not a folder"]),
    ("a-previous-run", _previous, {}, ["already holds files", "previous `simulate` run", "results.csv",
                                       "simulate.json", "--overwrite"]),
    ("a-previous-run-of-another-kind", _previous_other_kind, {},
     ["previous `run` run", "summary.json", "tips.png", "--overwrite"]),
    ("files-of-no-run", _user_files, {}, ["already holds files: notes.txt", "--overwrite"]),
    ("files-of-no-run-with-overwrite", _user_files, {"overwrite": True},
     ["files flexfmu did not write: notes.txt", "move these away"]),
    ("a-user-file-beside-a-run-with-overwrite", _user_file_beside_a_run, {"overwrite": True},
     ["did not write: notes.txt"]),
    ("a-subfolder-with-overwrite", _subfolder_beside_a_run, {"overwrite": True}, ["did not write: plots/"]),
    ("a-listed-name-that-is-a-folder", _listed_name_is_a_folder, {"overwrite": True}, ["did not write: results.csv/"]),
    ("many-files-are-summarized", _many_files, {}, ["f0.dat, f1.dat", "and 3 more"]),
]


@pytest.mark.parametrize("setup, kw, words", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_refused_before_the_block_runs(setup, kw, words, tmp_path):
    out_dir = setup(tmp_path)
    before = sorted(p.name for p in out_dir.iterdir()) if out_dir.is_dir() else None
    entered = []
    with pytest.raises(OutputError) as e:
        with prepare_output(out_dir, **kw):
            entered.append(True)
    assert not entered
    msg = str(e.value)
    assert msg.startswith(f"output folder {out_dir}:")
    for w in words:
        assert w in msg
    assert isinstance(e.value, ConfigError) and e.value.problems[0].key == "--out"
    if before is not None:                      # nothing deleted, nothing but the lock added
        assert sorted(p.name for p in out_dir.iterdir() if p.name != LOCK) == [b for b in before if b != LOCK]


def test_refusing_overwrite_deletes_nothing(tmp_path):
    """One unknown file: --overwrite refuses as a whole, the previous run's files stay."""
    _user_file_beside_a_run(tmp_path)
    with pytest.raises(OutputError):
        with prepare_output(tmp_path / "o", overwrite=True):
            pass
    assert (tmp_path / "o" / "results.csv").read_text() == "old\n"
    assert (tmp_path / "o" / "notes.txt").read_text() == "mine"


# --------------------------------------------------------------------------- legal
def test_a_new_nested_folder_gets_a_manifest(tmp_path):
    d = tmp_path / "a" / "b" / "c"
    with prepare_output(d, kind="run", command="flexfmu run A1.toml") as out:
        assert out.path == d and d.is_dir()
        m = _manifest(d)                           # written before any work: a crash leaves it
        assert m["kind"] == "run" and m["outcome"] == "running" and m["files"] == []
        p = out.record("results.csv")
        assert p == d / "results.csv"
        assert _manifest(d)["files"] == ["results.csv"]  # declared before it is written
        out.record("results.csv")                   # twice: listed once
    m = _manifest(d)
    assert m["command"] == "flexfmu run A1.toml" and m["files"] == ["results.csv"]
    assert m["outcome"] == "finished" and m["ended"] >= m["started"] and m["pid"] == os.getpid()


def test_overwrite_clears_the_previous_runs_files_only(tmp_path):
    d = tmp_path / "o"
    _previous_run(d, kind="run", files=("results.csv", "summary.json", "tips.png", "extra.csv"))
    with prepare_output(d, kind="simulate", overwrite=True) as out:
        assert sorted(p.name for p in d.iterdir()) == sorted([LOCK, MANIFEST])   # extra.csv: listed, deleted
        out.record("results.csv").write_text("new\n")
    assert _manifest(d)["kind"] == "simulate" and _manifest(d)["files"] == ["results.csv"]


def test_overwrite_clears_the_temporary_twin_of_an_interrupted_write(tmp_path):
    d = tmp_path / "o"
    _previous_run(d)
    (d / "simulate.json.tmp").write_text('{"half')
    (d / "notes.tmp").write_text("mine")                # not a twin of a known name
    with pytest.raises(OutputError, match="did not write: notes.tmp"):
        with prepare_output(d, overwrite=True):
            pass
    (d / "notes.tmp").unlink()
    with prepare_output(d, overwrite=True):
        assert sorted(p.name for p in d.iterdir()) == sorted([LOCK, MANIFEST])


def test_overwrite_clears_known_result_names_without_a_manifest(tmp_path):
    """A folder from before manifests existed: the known result names may go."""
    d = tmp_path / "o"
    d.mkdir()
    for f in ("results.csv", "simulate.json", "summary.json", "libration.png", "tips.png"):
        (d / f).write_text("old")
    with prepare_output(d, overwrite=True):
        assert sorted(p.name for p in d.iterdir()) == sorted([LOCK, MANIFEST])


def test_an_unreadable_manifest_still_allows_the_known_names(tmp_path):
    d = tmp_path / "o"
    d.mkdir()
    (d / MANIFEST).write_text("{not json")
    (d / "results.csv").write_text("old")
    with pytest.raises(OutputError, match="already holds files: results.csv"):
        with prepare_output(d):
            pass
    with prepare_output(d, overwrite=True):
        assert not (d / "results.csv").exists()


def test_a_folder_with_only_a_lock_and_a_manifest_is_empty(tmp_path):
    """A run that failed before writing anything does not block the next one."""
    d = tmp_path / "o"
    with pytest.raises(RuntimeError):
        with prepare_output(d):
            raise RuntimeError("boom")
    assert _manifest(d)["outcome"] == "error: RuntimeError"
    with prepare_output(d) as out:
        assert out.path == d


def test_an_interrupted_block_is_recorded_and_unlocked(tmp_path):
    d = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt):
        with prepare_output(d) as out:
            out.record("results.csv").write_text("partial\n")
            raise KeyboardInterrupt
    assert _manifest(d)["outcome"] == "interrupted" and _manifest(d)["files"] == ["results.csv"]
    with prepare_output(d, overwrite=True):           # the lock was released
        assert not (d / "results.csv").exists()


@pytest.mark.parametrize("name", ["../x", "/abs/x", "a/b", "", LOCK, MANIFEST, ".."])
def test_record_takes_plain_names_only(name, tmp_path):
    with prepare_output(tmp_path / "o") as out:
        with pytest.raises(ValueError, match="plain file name"):
            out.record(name)


def test_unknown_kind_is_refused(tmp_path):
    with pytest.raises(ValueError, match="kind must be one of"):
        prepare_output(tmp_path, kind="simulation")
    assert not (tmp_path / MANIFEST).exists()


# --------------------------------------------------------------------------- locks and permissions
def test_a_second_run_into_a_locked_folder_refuses(tmp_path):
    d = tmp_path / "o"
    with prepare_output(d):
        with pytest.raises(OutputError, match="another flexfmu run is writing into it"):
            with prepare_output(d, overwrite=True):
                pass
    with prepare_output(d):                         # released on exit
        pass


def test_a_lock_held_by_another_process_refuses(tmp_path):
    d = tmp_path / "o"
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys
            from flexfmu.outdir import prepare_output
            with prepare_output({str(d)!r}, kind="run"):
                print("locked", flush=True)
                sys.stdin.read()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError) as e:
            with prepare_output(d):
                pass
        assert f"lock {d / LOCK} is held" in str(e.value) and "choose another --out" in str(e.value)
    finally:
        holder.stdin.close()
        assert holder.wait(timeout=30) == 0
    with prepare_output(d):
        pass


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_refuses(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    try:
        with pytest.raises(OutputError, match="not writable"):
            with prepare_output(d):
                pass
    finally:
        d.chmod(0o755)


def test_an_unwritable_folder_refuses(tmp_path, monkeypatch):
    """The same check for any user (root included): the lock file cannot be created."""
    import flexfmu.outdir as od

    real = os.open

    def denied(path, *a, **k):
        if str(path).endswith(LOCK):
            raise PermissionError(13, "Permission denied")
        return real(path, *a, **k)

    monkeypatch.setattr(od.os, "open", denied)
    with pytest.raises(OutputError) as e:
        with prepare_output(tmp_path / "o"):
            pass
    assert str(e.value) == f"output folder {tmp_path / 'o'}: not writable (Permission denied on {LOCK})"
