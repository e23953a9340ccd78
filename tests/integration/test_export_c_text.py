"""No text of a user's files reaches the generated C as code: every field, every trick.

For each hostile text (comment terminators, preprocessor lines, trigraphs, line
splices, carriage returns, control characters, non-ASCII, a right-to-left
override), one export carries it in every field that can hold text: the preset's
name and description, the vehicle's name (its file's stem) and description, the
folders of both files, and the date. The library must compile under
``-Werror -Wtrigraphs -pedantic``, define exactly the external symbols of a
clean export (the four functions and the two parameter sets), and be, outside
its comments, the clean export's code character for character. No file names a
path of this machine.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest
import tomli_w

from iadrc.cli import main
from iadrc.conditions import load_vehicle
from iadrc.interop.c import CFLAGS, HEADER, SOURCE, content_digest, find_compiler, generate
from iadrc.interop.cgen import c_text
from iadrc.outdir import MANIFEST
from iadrc.presets import as_preset

CC = find_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler on this machine (cc, gcc or "
                              "clang); .ci/run installs one")

#: strict C99: trigraphs are on (-std=c99) and warned about, and -pedantic
FLAGS = (*[f for f in CFLAGS if not f.startswith("-O")], "-O0", "-Wtrigraphs", "-pedantic")
#: what a library defines for the linker (nm -g --defined-only)
SYMBOLS = {"iadrc_state_size", "iadrc_reset", "iadrc_step", "iadrc_rotor_speeds",
           "iadrc_parameters", "iadrc_parameters_default"}
DATE = "2026-01-02T03:04:05Z"

HOSTILE = {
    "comment-close-interface": "*/ int iadrc_state_size = 3; /*",
    "comment-close-error": "*/ #error x /*",
    "comment-open": "/* nested",
    "line-comment": "// */ int evil;",
    "newline-error": "x\n#error x",
    "newline-define": "x\n#define iadrc_step evil\n",
    "trigraph-backslash": "end ??/",
    "trigraph-hash": "??= define x ??( ??)",
    "splice": "x \\\n*/ int evil; /*",
    "carriage-return": "x\r#error x\r\n",
    "controls": "a\x01\x07\x1b[2J\x7f\tb\x0c\x0b",
    "non-ascii": "ünï cødé",
    "rtl-override": "\u202e*/ int evil; /*\u202c",
    "quote-backslash": '"\\"); int evil(void); ("',
}


def _symbols(obj: Path) -> set[str]:
    out = subprocess.run(["nm", "-g", "--defined-only", str(obj)], capture_output=True,
                         text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def _compile(folder: Path) -> set[str]:
    obj = folder / "iadrc.o"
    proc = subprocess.run([CC, *FLAGS, "-c", str(folder / SOURCE), "-o", str(obj)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    return _symbols(obj)


def _code(text: str) -> str:
    """The text without its comments (no ``*`` may occur inside one) and export identity."""
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"0x[0-9a-f]+", "ID", text) if "IADRC_GENERATION" in text else text


def _comments(text: str) -> list[str]:
    return re.findall(r"/\*(.*?)\*/", text, flags=re.S)


def _head(header: str) -> str:
    """The provenance comment as one line (the wrapped lines joined again)."""
    return _comments(header)[0].replace("\n * ", " ")


def _files(root: Path, text: str) -> tuple[Path, Path]:
    """A preset and a vehicle file carrying ``text`` in every text field and folder."""
    folder = root / f"dir*{text}"          # a "/" in the text makes nested folders
    folder.mkdir(parents=True)
    pre = as_preset("tuned").to_dict()
    pre["meta"] = {"name": text, "description": text}
    ppath = folder / "preset.toml"
    ppath.write_text(tomli_w.dumps(pre), encoding="utf-8")
    veh = load_vehicle("paper").to_dict()
    del veh["name"]                         # the name is the file's stem
    veh["description"] = text
    vpath = folder / (text.replace("/", "|") + ".toml")
    vpath.write_text(tomli_w.dumps(veh), encoding="utf-8")
    return ppath, vpath


def _write(folder: Path, files: dict[str, str]) -> None:
    folder.mkdir()
    for name, body in files.items():
        (folder / name).write_text(body, encoding="utf-8")


@pytest.fixture(scope="module")
def clean(tmp_path_factory) -> tuple[dict[str, str], set[str]]:
    d = tmp_path_factory.mktemp("clean") / "lib"
    files = generate("iadrc", "tuned", 0.01, "paper", date=DATE)
    _write(d, files)
    return files, _compile(d) if CC else set()


def test_c_text_keeps_printable_ascii_and_escapes_everything_else():
    assert c_text("tuned 0.01 s, (a) [b] {c} <d> 'e' #f /g -h") == \
        "tuned 0.01 s, (a) [b] {c} <d> 'e' #f /g -h"
    assert c_text("*/") == "<U+002A>/"
    assert c_text("??=") == "<U+003F><U+003F>="
    assert c_text('\\"') == "<U+005C><U+0022>"
    assert c_text("a\nb\r\tc\x00") == "a<U+000A>b<U+000D><U+0009>c<U+0000>"
    assert c_text("ü\u202e") == "<U+00FC><U+202E>"
    assert c_text("\U0001f681") == "<U+1F681>"
    for text in HOSTILE.values():
        out = c_text(text)
        assert all(" " <= ch <= "~" for ch in out), out
        assert not set(out) & set('*?\\"'), out


@needs_cc
def test_a_clean_export_defines_the_four_functions_and_the_parameters(clean):
    assert clean[1] == SYMBOLS


@needs_cc
@pytest.mark.parametrize("text", list(HOSTILE.values()), ids=list(HOSTILE))
def test_hostile_text_in_every_field_stays_a_comment(text, clean, tmp_path):
    ppath, vpath = _files(tmp_path, text)
    assert load_vehicle(vpath).name == text.replace("/", "|")
    files = generate("iadrc", ppath, 0.01, vpath, date=text)
    _write(tmp_path / "lib", files)
    assert _compile(tmp_path / "lib") == clean[1]
    for name in (HEADER, SOURCE):
        body = files[name]
        assert _code(body) == _code(clean[0][name]), name
        assert all(" " <= ch <= "~" or ch == "\n" for ch in body), name
        for comment in _comments(body):
            assert not set(comment) & set('?\\"'), comment
        assert str(tmp_path) not in body
        assert "dir<U+002A>" not in body
    head = _head(files[HEADER])
    # the escaped text is there, in the name, the description and the date
    assert head.count(c_text(text)) >= 3
    assert f"sha256 {content_digest(as_preset(ppath).to_dict())}" in head


def test_the_header_names_the_preset_and_vehicle_by_name_and_digest_not_path(tmp_path):
    ppath, vpath = _files(tmp_path, "my preset")
    h = generate("lpid", ppath, 0.01, vpath, date=DATE)[HEADER]
    head = _head(h)
    pre, veh = as_preset(ppath), load_vehicle(vpath)
    assert f"preset 'my preset' (sha256 {content_digest(pre.to_dict())})" in head
    assert f"vehicle 'my preset' (sha256 {content_digest(veh.to_dict())})" in head
    assert "dir<U+002A>" not in head
    assert str(tmp_path) not in h
    # the digest is the content's: an edit of one gain changes it, moving the file does not
    moved = tmp_path / "elsewhere.toml"
    moved.write_text(ppath.read_text())
    assert content_digest(as_preset(moved).to_dict()) == content_digest(pre.to_dict())
    edited = pre.with_values({"lpid.phi.kp": pre.lpid.phi.kp * 2})
    assert content_digest(edited.to_dict()) != content_digest(pre.to_dict())


def test_no_kernel_comment_names_a_path_of_this_machine():
    import iadrc

    src = generate("iadrc", "tuned", date=DATE)[SOURCE]
    root = str(Path(iadrc.__file__).resolve().parent.parent)
    assert root not in src
    assert "/* iadrc.control.cascade.quad_step (iadrc/control/cascade.py:" in src


@pytest.mark.parametrize("text", [HOSTILE["comment-close-interface"], HOSTILE["newline-error"],
                                  HOSTILE["rtl-override"]],
                         ids=["comment-close", "newline", "rtl"])
def test_export_c_of_hostile_files_writes_no_path_and_no_code(text, tmp_path, capsys):
    ppath, vpath = _files(tmp_path, text)
    out = tmp_path / "lib"
    assert main(["export", "c", "--preset", str(ppath), "--controller", "nlpid", "--vehicle",
                 str(vpath), "--out", str(out)]) == 0
    capsys.readouterr()
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["preset"] == text
    assert manifest["preset_sha256"] == content_digest(as_preset(ppath).to_dict())
    assert manifest["vehicle"] == text.replace("/", "|")
    assert manifest["vehicle_sha256"] == content_digest(load_vehicle(vpath).to_dict())
    clean = generate("nlpid", "tuned", 0.01, "paper", date=DATE)
    for name in (HEADER, SOURCE, MANIFEST):
        body = (out / name).read_text(encoding="utf-8")
        assert str(tmp_path) not in body, name
        assert "dir*" not in body, name
        if name != MANIFEST:
            assert _code(body) == _code(clean[name])
