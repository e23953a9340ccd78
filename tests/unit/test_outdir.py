"""Output folders: checked before the work, a manifest after it, nothing written outside."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iadrc.errors import ConfigError
from iadrc.io import atomic_path, atomic_write
from iadrc.outdir import (
    LOCK,
    MANIFEST,
    OutputFolder,
    check_output_file,
    hold_output_file,
    release_at_end,
    safe_name,
)


def _write(folder: OutputFolder, *parts: str, text: str = "x") -> Path:
    with atomic_write(folder.path(*parts)) as fh:
        fh.write(text)
    return folder.root.joinpath(*parts)


def _manifest(root: Path) -> dict:
    return json.loads((root / MANIFEST).read_text(encoding="utf-8"))


# ---------------------------------------------------------------------------
# the manifest and stale files
# ---------------------------------------------------------------------------
def test_commit_writes_the_manifest_with_the_files_and_provenance(tmp_path):
    out = tmp_path / "out"
    f = OutputFolder(out).check()
    assert sorted(p.name for p in out.iterdir()) == [LOCK]  # made only to hold it
    _write(f, "a.csv")
    _write(f, "figures", "b.png")
    f.commit({"command": "test", "iadrc_version": "9"})
    doc = _manifest(out)
    assert doc["files"] == ["a.csv", "figures/b.png"]
    assert doc["command"] == "test"
    assert doc["iadrc_version"] == "9"


def test_a_rerun_removes_the_stale_files_of_the_earlier_manifest(tmp_path):
    out = tmp_path / "out"
    first = OutputFolder(out).check()
    _write(first, "result.csv")
    _write(first, "figures", "case_a.png")
    _write(first, "figures", "case_b.png")
    first.commit()
    (out / "notes.txt").write_text("the user's own file, added later")
    second = OutputFolder(out).check()  # a previous output folder: accepted
    _write(second, "result.csv", text="new")
    _write(second, "figures", "case_a.png")
    second.commit()
    assert not (out / "figures" / "case_b.png").exists()  # stale: removed
    assert (out / "figures" / "case_a.png").exists()
    assert (out / "result.csv").read_text() == "new"
    assert (out / "notes.txt").exists()  # never listed: never removed
    assert _manifest(out)["files"] == ["figures/case_a.png", "result.csv"]


def test_a_hostile_manifest_cannot_delete_outside_the_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    absolute = tmp_path / "absolute.txt"
    absolute.write_text("keep me too")
    (out / MANIFEST).write_text(json.dumps({"files": ["../victim.txt", str(absolute),
                                                      "sub/../../victim.txt"]}))
    f = OutputFolder(out).check()
    _write(f, "result.csv")
    f.commit()
    assert victim.read_text() == "keep me"
    assert absolute.read_text() == "keep me too"


@pytest.mark.parametrize("content", ["{not json", "[1, 2]", '"files"', "\xff"])
def test_an_unreadable_manifest_is_refused_naming_the_option(tmp_path, content):
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST).write_text(content, encoding="latin-1")
    with pytest.raises(ConfigError, match=rf"^--out = '{out}' is invalid: a folder with a "
                                          rf"readable \{MANIFEST}"):
        OutputFolder(out).check()


# ---------------------------------------------------------------------------
# what check() refuses and accepts
# ---------------------------------------------------------------------------
def test_a_folder_with_a_users_file_and_no_manifest_is_refused(tmp_path):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("work of months")
    with pytest.raises(ConfigError, match=r"--out = .*thesis.* no \.iadrc-manifest\.json"):
        OutputFolder(out).check()
    with pytest.raises(ConfigError, match=r"^--dir = "):
        OutputFolder(out, "--dir").check()
    assert (out / "chapter1.tex").read_text() == "work of months"


def test_empty_folders_and_folders_of_sub_folders_are_accepted(tmp_path):
    (tmp_path / "empty").mkdir()
    OutputFolder(tmp_path / "empty").check()
    (tmp_path / "nested" / "tune").mkdir(parents=True)
    OutputFolder(tmp_path / "nested").check()


def test_files_in_the_way_are_refused(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(ConfigError, match=r"^--out = .*afile' is invalid: .*an existing file"):
        OutputFolder(afile).check()
    with pytest.raises(ConfigError, match=r"^--out = .*afile/sub/out' is invalid: .*is a file"):
        OutputFolder(afile / "sub" / "out").check()
    with pytest.raises(ConfigError, match=r"^--checkpoint = .*afile/x\.ckpt.*is a file"):
        check_output_file(afile / "x.ckpt", "--checkpoint")
    assert afile.read_text() == "x"


@pytest.mark.parametrize("path", ["", " ", "\t"])
def test_an_empty_path_is_refused(path):
    with pytest.raises(ConfigError, match="not empty"):
        OutputFolder(path)
    with pytest.raises(ConfigError, match="not empty"):
        check_output_file(path, "--out")


def test_temporaries_of_a_killed_run_are_cleaned_and_do_not_count_as_files(tmp_path):
    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    part1 = out / ".result.csv.abc123.part"
    part2 = out / "figures" / ".a.png.xyz.part"
    part1.write_text("half")
    part2.write_text("half")
    keep = out / "figures" / "keep.part"  # not a temporary's name
    keep.write_text("x")
    OutputFolder(out).check()  # only temporaries at the top: not a foreign folder
    assert not part1.exists()
    assert not part2.exists()
    assert keep.exists()


def test_an_interrupted_atomic_write_leaves_no_temporary(tmp_path):
    target = tmp_path / "result.npz"

    def half_write() -> None:
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        half_write()
    assert list(tmp_path.iterdir()) == []


def test_unwritable_folders_are_refused_naming_the_option(tmp_path, monkeypatch):
    # the tests run as root, for whom everything is writable: pretend with os.access
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access

    def access(path, mode, *a, **kw):
        if Path(path) == ro and mode & os.W_OK:
            return False
        return real(path, mode, *a, **kw)

    monkeypatch.setattr(os, "access", access)
    with pytest.raises(ConfigError, match=rf"^--out = '{ro}' is invalid: .*not writable"):
        OutputFolder(ro).check()
    with pytest.raises(ConfigError, match=r"^--out = .*new/deeper.*not writable"):
        OutputFolder(ro / "new" / "deeper").check()  # created inside ro: refused too
    with pytest.raises(ConfigError, match=r"^--checkpoint = .*not writable"):
        check_output_file(ro / "t.ckpt", "--checkpoint")
    OutputFolder(tmp_path / "elsewhere").check()  # the rest stays writable


def test_check_output_file_refuses_folders_and_read_only_files(tmp_path, monkeypatch):
    (tmp_path / "d").mkdir()
    with pytest.raises(ConfigError, match="^--out = .*an existing folder"):
        check_output_file(tmp_path / "d", "--out")
    ro = tmp_path / "ro.toml"
    ro.write_text("x")
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m, *a, **k: False if Path(p) == ro
                        else real(p, m, *a, **k))
    with pytest.raises(ConfigError, match="^--out = .*read-only"):
        check_output_file(ro, "--out")
    assert check_output_file(tmp_path / "new.toml", "--out") == tmp_path / "new.toml"


# ---------------------------------------------------------------------------
# holding the folder (another process holding it: tests/integration/test_folder_lock.py)
# ---------------------------------------------------------------------------
def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def test_a_folder_made_to_hold_a_run_that_wrote_nothing_is_removed_with_its_parents(tmp_path):
    out = tmp_path / "a" / "b" / "out"
    f = OutputFolder(out).check()
    assert f.held
    assert _tree(tmp_path) == {"a", "a/b", "a/b/out", f"a/b/out/{LOCK}"}
    f.release()
    assert not f.held
    assert _tree(tmp_path) == set()
    f.release()  # a second release does nothing
    assert _tree(tmp_path) == set()


def test_a_folder_that_existed_stays_and_only_the_lock_file_goes(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with OutputFolder(out).check():
        assert (out / LOCK).is_file()
    assert out.is_dir()
    assert list(out.iterdir()) == []


def test_a_run_that_wrote_keeps_its_folder_and_leaves_no_lock_file(tmp_path):
    out = tmp_path / "new" / "out"
    with OutputFolder(out).check() as f:
        _write(f, "result.csv")
        f.commit()
    assert _tree(tmp_path) == {"new", "new/out", f"new/out/{MANIFEST}", "new/out/result.csv"}
    assert _manifest(out)["files"] == ["result.csv"]


def test_the_lock_file_is_no_output_name(tmp_path):
    f = OutputFolder(tmp_path / "out").check()
    for name in (LOCK, MANIFEST, f".result.csv{LOCK}"):
        with pytest.raises(ValueError, match="reserved"):
            f.path(name)
    assert f.written == []
    f.release()


def test_a_stale_lock_file_alone_is_no_foreign_file_and_is_taken_over(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    # what a run killed (kill -9) before it wrote anything leaves: its lock file, no manifest
    (out / LOCK).write_text('{"pid": 999999999, "command": "iadrc campaign x", "since": 0}')
    (out / ".t.toml.iadrc-lock").write_text("")  # a killed tune's, beside its file
    f = OutputFolder(out).check()
    doc = json.loads((out / LOCK).read_text())
    assert doc["pid"] == os.getpid()  # taken over: this run's name now
    _write(f, "result.csv")
    f.commit()
    assert _manifest(out)["files"] == ["result.csv"]
    f.release()
    assert _tree(out) == {".t.toml.iadrc-lock", MANIFEST, "result.csv"}
    OutputFolder(out).check().release()  # a lock file is no user's file: accepted again


def test_a_refused_check_leaves_no_lock_file(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST).write_text("{not json")
    with pytest.raises(ConfigError, match="readable"):
        OutputFolder(out).check()
    assert _tree(out) == {MANIFEST}
    # the refusal released its hold: the folder can be held again (after a fix)
    (out / MANIFEST).write_text('{"files": []}')
    OutputFolder(out).check().release()
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "chapter1.tex").write_text("work of months")
    with pytest.raises(ConfigError, match="no .iadrc-manifest.json"):
        OutputFolder(foreign).check()
    assert _tree(foreign) == {"chapter1.tex"}


def test_objects_of_one_process_share_its_hold(tmp_path):
    out = tmp_path / "out"
    first = OutputFolder(out).check()
    second = OutputFolder(out).check()  # this process already holds it: not refused
    fd_first = (out / LOCK).stat().st_ino
    first.release()
    assert (out / LOCK).is_file()  # still held by the second
    assert (out / LOCK).stat().st_ino == fd_first
    second.release()
    assert not out.exists()


def test_release_at_end_releases_what_the_block_took_and_nothing_else(tmp_path):
    outside = OutputFolder(tmp_path / "outside").check()
    with release_at_end():
        inner = OutputFolder(tmp_path / "inner").check()
        held = hold_output_file(tmp_path / "t.toml", "--out")
        assert (tmp_path / f".t.toml{LOCK}").is_file()
    assert not inner.held
    assert not held.held
    assert not (tmp_path / "inner").exists()
    assert not (tmp_path / f".t.toml{LOCK}").exists()
    assert outside.held
    outside.release()


def test_release_at_end_releases_on_an_interrupt(tmp_path):
    def interrupted() -> None:
        with release_at_end():
            OutputFolder(tmp_path / "out").check()
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted()
    assert _tree(tmp_path) == set()


def test_a_hold_that_is_garbage_is_released(tmp_path):
    OutputFolder(tmp_path / "out").check()  # dropped at once
    assert not (tmp_path / "out").exists()


def test_a_held_output_file_has_its_lock_file_beside_it(tmp_path):
    target = tmp_path / "tune" / "p.toml"
    with hold_output_file(target, "--out") as h:
        assert h.path == target
        assert h.lock_file == tmp_path / "tune" / f".p.toml{LOCK}"
        assert _tree(tmp_path) == {"tune", f"tune/.p.toml{LOCK}"}
        with hold_output_file(target, "--out"):  # shared in this process
            pass
        assert h.lock_file.is_file()
    assert _tree(tmp_path) == set()  # the folder made for it goes too
    with pytest.raises(ConfigError, match="^--checkpoint = .*existing folder"):
        hold_output_file(tmp_path, "--checkpoint")


def test_a_lock_file_removed_while_it_was_being_locked_is_locked_afresh(tmp_path, monkeypatch):
    import iadrc.outdir as outdir

    real = outdir.fcntl.flock
    calls = []

    def flock(fd, op):
        calls.append(op)
        if len(calls) == 1:  # the run that held the folder leaves just now: its file goes
            (tmp_path / "out" / LOCK).unlink()
        return real(fd, op)

    monkeypatch.setattr(outdir.fcntl, "flock", flock)
    with OutputFolder(tmp_path / "out").check():
        assert len(calls) == 2
        # the file on disk is the one held (a lock on the removed one would hold nothing)
        assert json.loads((tmp_path / "out" / LOCK).read_text())["pid"] == os.getpid()


def test_a_file_system_without_locks_is_warned_about_and_still_written(tmp_path, monkeypatch):
    import errno

    import iadrc.outdir as outdir

    def flock(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(outdir.fcntl, "flock", flock)
    out = tmp_path / "nfs"
    with pytest.warns(RuntimeWarning, match="would not be refused"):
        f = OutputFolder(out).check()
    assert not (out / LOCK).exists()
    _write(f, "result.csv")
    f.commit()
    f.release()
    assert _tree(out) == {MANIFEST, "result.csv"}


def test_a_hard_exit_releases_the_folders_this_process_holds(tmp_path):
    from iadrc.io import remove_live_temporaries

    f = OutputFolder(tmp_path / "new").check()
    g = OutputFolder(tmp_path / "old").check()
    _write(g, "result.csv")
    remove_live_temporaries()  # what cli._exit_now calls before os._exit
    assert _tree(tmp_path) == {"old", f"old/{MANIFEST}", "old/result.csv"}
    f.release()
    g.release()


def test_commit_never_removes_the_lock_or_another_output_folders_files(tmp_path):
    out = tmp_path / "out"
    replay = out / "replay-3"           # an output folder of its own inside this one
    replay.mkdir(parents=True)
    (replay / MANIFEST).write_text('{"files": ["result.csv"]}')
    (replay / "result.csv").write_text("replayed")
    live = out / "live"                 # one a run holds right now (no manifest yet)
    live.mkdir()
    (live / LOCK).write_text("")
    (live / "x.csv").write_text("being written")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "data.csv").write_text("not ours")
    (out / "link").symlink_to(elsewhere, target_is_directory=True)
    (out / "old.csv").write_text("stale")
    listed = ["replay-3/result.csv", "live/x.csv", "link/data.csv", LOCK, "old.csv"]
    (out / MANIFEST).write_text(json.dumps({"files": listed}))
    f = OutputFolder(out).check()
    _write(f, "result.csv")
    f.commit()
    assert (out / LOCK).is_file()  # still held
    f.release()
    assert not (out / "old.csv").exists()  # the previous run's: removed
    assert (replay / "result.csv").read_text() == "replayed"
    assert (live / "x.csv").read_text() == "being written"
    assert (elsewhere / "data.csv").read_text() == "not ours"


def test_temporaries_inside_another_output_folder_are_left_to_it(tmp_path):
    out = tmp_path / "out"
    inner = out / "replay-3"
    inner.mkdir(parents=True)
    (inner / LOCK).write_text("")                 # a replay writing right now
    theirs = inner / ".result.csv.abc.part"
    theirs.write_text("half")
    ours = out / "figures" / ".a.png.xyz.part"    # a plain sub-folder of this one
    ours.parent.mkdir()
    ours.write_text("half")
    OutputFolder(out).check().release()
    assert theirs.read_text() == "half"
    assert not ours.exists()


# ---------------------------------------------------------------------------
# names
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("part", ["..", ".", "", "a/b", "../x", "a\\b", "x\0y", "/abs"])
def test_path_refuses_parts_that_are_not_plain_names(tmp_path, part):
    f = OutputFolder(tmp_path / "out").check()
    with pytest.raises(ValueError, match="not a plain name"):
        f.path(part)
    with pytest.raises(ValueError, match="not a plain name"):
        f.path("figures", part)
    assert f.written == []


HOSTILE = ["../../x", "/abs/x", "..", "", ".", ".hidden", "a\0b", "é/ü", "名前", "-rf",
           "x" * 500, "con:", "a\nb", "~", "$HOME", " "]


@pytest.mark.parametrize("text", HOSTILE)
def test_safe_name_of_hostile_names(tmp_path, text):
    s = safe_name(text)
    assert s not in ("", ".", "..")
    assert not s.startswith((".", "-"))
    assert len(s) <= 120
    assert set(s) <= set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._+-")
    p = OutputFolder(tmp_path).path(s + ".png")
    assert p.parent == tmp_path


@settings(max_examples=300, derandomize=True, deadline=None, database=None)
@given(st.text(max_size=200))
def test_safe_name_always_names_a_plain_file_inside(text):
    s = safe_name(text)
    assert s.strip(".")
    assert "/" not in s
    assert "\\" not in s
    assert "\0" not in s
    assert not s.startswith((".", "-"))
    assert len(s) <= 120
    root = Path("/root-of-out")
    assert (root / f"{s}.png").resolve().parent == root
    assert safe_name(s) == s  # idempotent: a safe name stays as it is
