"""The mutation check's list format and runner (on a toy tree, not the project)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location("mutation", Path(__file__).parents[2] / "tools" / "mutation.py")
mutation = importlib.util.module_from_spec(_SPEC)
sys.modules["mutation"] = mutation  # dataclasses look their module up there
_SPEC.loader.exec_module(mutation)


def test_a_line_gives_file_texts_and_tests():
    m = mutation.parse_line("a/b.py  'x < 1'  \"x <= 1\"  tests/t.py tests/u.py::test_v  # survives: same", "l:3")
    assert (m.path, m.original, m.replacement, m.tests, m.accepted) == (
        "a/b.py", "x < 1", "x <= 1", ("tests/t.py", "tests/u.py::test_v"), "same")
    assert mutation.parse_line("   # a comment", "l:4") is None
    assert mutation.parse_line("", "l:5") is None


@pytest.mark.parametrize(("line", "message"), [
    ("a.py 'x' 'y'", "l:1: expected file, original, replacement and tests, found 3 fields"),
    ("a.py 'x' 'x' t.py", "l:1: the replacement equals the original"),
    ("a.py 'x 'y' t.py", "l:1: No closing quotation"),
])
def test_bad_lines_name_their_place(line, message):
    with pytest.raises(mutation.ListError, match=message):
        mutation.parse_line(line, "l:1")


def test_the_original_must_occur_once(tmp_path):
    (tmp_path / "m.py").write_text("a = 1\nb = 1\n")
    lst = tmp_path / "list.txt"
    lst.write_text("m.py ' = 1' ' = 2' t.py\n")
    with pytest.raises(mutation.ListError, match=r"list.txt:1: the original text occurs 2 times in m.py"):
        mutation.read_lists([lst], tmp_path)
    lst.write_text("# first line\nnone.py 'a' 'b' t.py\n")
    with pytest.raises(mutation.ListError, match="list.txt:2: no file none.py"):
        mutation.read_lists([lst], tmp_path)
    lst.write_text("m.py 'a = 1' 'a = 2' t.py\n")
    assert [m.source for m in mutation.read_lists([lst], tmp_path)] == ["list.txt:1"]


def test_runner_kills_survives_times_out_and_restores(tmp_path):
    tree = tmp_path / "tree"
    tree.mkdir()
    source = "def f():\n    return 1  # one\n"
    (tree / "toy.py").write_text(source)
    (tree / "test_toy.py").write_text("from toy import f\n\n\ndef test_f():\n    assert f() == 1\n")

    def mutant(original, replacement):
        return mutation.Mutant("l:1", "toy.py", original, replacement, ("test_toy.py",), "")

    mutation.preload()  # as the tool does: else each forked pytest imports (and rewrites) hypothesis again
    jobs = [
        (None, ("test_toy.py",), 60.0),
        (mutant("return 1", "return 2"), ("test_toy.py",), 60.0),
        (mutant("# one", "# two"), ("test_toy.py",), 60.0),
        (mutant("return 1", "while True: pass"), ("test_toy.py",), 3.0),
    ]
    got = {index: outcome.status for index, outcome in mutation.run_all([tree], jobs)}
    assert got == {0: "survived", 1: "killed", 2: "survived", 3: "timeout"}
    assert (tree / "toy.py").read_text() == source


def test_the_project_lists_match_the_tree():
    """Every mutant of tools/mutants/ finds its original text exactly once, so that a
    refactor that moves a line cannot silently drop the bug it seeds."""
    root = Path(__file__).parents[2]
    proc = subprocess.run([sys.executable, str(root / "tools" / "mutation.py"), "--check"], cwd=root,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "each found once in its file" in proc.stdout
