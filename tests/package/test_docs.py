"""The examples in README.md and docs/*.md, run or checked.

- ```yaml blocks: a mission validates (with the skills the docs define in
  ```python blocks), a scene passes the scene schema (and loads, unless it
  is the format's reference listing); a block whose first line is
  ``# file: NAME`` is written to a scratch folder under that name.
- ``<!-- output: reparto ... -->`` before an indented block: the command,
  run in that folder, prints exactly the block's lines.
- ```python blocks compile; the tree tests among them run.
- every ``reparto ...`` command line in an indented block parses with the
  CLI's own parser (so no example uses a removed option), and the cheap,
  read-only ones (validate, show, skills, schema to stdout) run and succeed.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest
import yaml
from reparto.framework.cli import main, make_parser
from reparto.framework.mission import parse_mission
from reparto.framework.registry import Registry, installed
from reparto.framework.schema import scene_schema
from reparto.framework.skill import Skill
from reparto.framework.validate import check_mission

REPO = Path(__file__).resolve().parents[2]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), *sorted((REPO / "docs").glob("*/*.md"))]
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)
OUTPUT = re.compile(r"<!-- output: (.+?) -->\n\n((?:    .*\n|\n)+)")
RUN_SAFE = {"validate", "show", "skills", "schema"}


def blocks(lang: str) -> list[tuple[str, str]]:
    return [
        (f"{p.relative_to(REPO)}#{i}", m.group(2))
        for p in DOCS
        for i, m in enumerate(FENCE.finditer(p.read_text(encoding="utf-8")))
        if m.group(1) == lang
    ]


def command_lines() -> list[tuple[str, str]]:
    """``reparto ...`` lines of indented blocks (continuations joined),
    up to a shell operator or comment."""
    out = []
    for p in DOCS:
        text = p.read_text(encoding="utf-8").replace("\\\n", " ")
        for line in text.splitlines():
            m = re.match(r"^    (?:\S+ && )?(?:\.venv/bin/)?reparto (.*)$", line)
            if m and not re.search(r"\[-", m.group(1)):  # a usage synopsis ([-o DIR]) is no example
                words = shlex.split(re.split(r"\s(?:[>|#]|&&)\s?", m.group(1) + " ", maxsplit=1)[0])
                out.append((f"{p.relative_to(REPO)}: reparto {m.group(1)[:40]}", words))
    return out


def doc_skills() -> dict[str, type[Skill]]:
    """The skill classes the docs' python blocks define (``dock``)."""
    found = {}
    for where, code in blocks("python"):
        if "class " in code and "(Skill)" in code:
            ns: dict = {}
            exec(compile(code, where, "exec"), ns)  # noqa: S102 - the docs' own example
            found |= {v.name: v for v in ns.values() if isinstance(v, type) and issubclass(v, Skill) and v is not Skill}
    return found


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """The docs' ``# file:`` blocks, written out."""
    d = tmp_path_factory.mktemp("docs")
    for _where, text in blocks("yaml"):
        first = text.splitlines()[0]
        if first.startswith("# file: "):
            (d / first[len("# file: ") :].strip()).write_text(text, encoding="utf-8")
    return d


def test_the_docs_have_examples_of_each_kind(scratch):
    assert len(blocks("yaml")) >= 5 and len(blocks("python")) >= 4 and len(command_lines()) >= 10
    assert list(scratch.iterdir())


@pytest.mark.parametrize("where, text", blocks("python"), ids=[w for w, _ in blocks("python")])
def test_python_examples_compile(where, text):
    compile(text, where, "exec")


@pytest.mark.parametrize(
    "where, text", [(w, t) for w, t in blocks("python") if "def test_" in t and "my_skills" not in t]
)
def test_tree_test_examples_pass(where, text, monkeypatch):
    monkeypatch.chdir(REPO)
    ns: dict = {}
    exec(compile(text, where, "exec"), ns)  # noqa: S102
    tests = [f for name, f in ns.items() if name.startswith("test_")]
    assert tests
    for test in tests:
        test()


@pytest.mark.parametrize(
    "where, text",
    [(w, t) for w, t in blocks("yaml") if re.search(r"^mission:", t, re.M) and not re.search(r"^batch:", t, re.M)],
)
def test_mission_examples_validate(where, text, monkeypatch):
    monkeypatch.chdir(REPO)
    mission = parse_mission(text, str(REPO / "missions" / "docs_example.yaml"))  # as if beside the shipped ones
    registry = Registry(dict(installed().skills) | doc_skills())
    errors = check_mission(mission, registry)
    if text.startswith("# file: "):  # written to show errors; its output is checked below
        assert errors
    else:
        assert errors == []


@pytest.mark.parametrize(
    "where, text",
    [(w, t) for w, t in blocks("yaml") if re.search(r"^scene:", t, re.M) and not re.search(r"^mission:", t, re.M)],
)
def test_scene_examples_pass_the_schema(where, text, tmp_path):
    import jsonschema

    doc = yaml.safe_load(text)
    assert list(jsonschema.Draft202012Validator(scene_schema()).iter_errors(doc)) == []
    if "extends" in doc:  # a variant: it loads on top of the shipped scene
        from reparto.framework.scene import load_scene

        path = tmp_path / f"{doc['scene']}.yaml"
        path.write_text(text, encoding="utf-8")
        assert load_scene(path).name == doc["scene"]


def _outputs() -> list[tuple[str, str, list[str]]]:
    out = []
    for p in DOCS:
        for m in OUTPUT.finditer(p.read_text(encoding="utf-8")):
            lines = [line[4:] for line in m.group(2).splitlines() if line.strip()]
            out.append((str(p.relative_to(REPO)), m.group(1), lines))
    return out


@pytest.mark.parametrize("where, command, expected", _outputs(), ids=[c for _, c, _ in _outputs()])
def test_documented_output_is_what_the_command_prints(where, command, expected, scratch, monkeypatch, capsys):
    monkeypatch.chdir(scratch)
    words = shlex.split(command)
    assert words[0] == "reparto"
    main(words[1:])
    out, err = capsys.readouterr()
    assert (out + err).splitlines() == expected


@pytest.mark.parametrize("where, words", command_lines(), ids=[w for w, _ in command_lines()])
def test_command_examples_parse_and_the_safe_ones_run(where, words, monkeypatch, capsys):
    monkeypatch.chdir(REPO)
    args = make_parser().parse_args(words)  # exits 2 on an unknown option or subcommand
    if args.command in RUN_SAFE and not getattr(args, "output", None):
        missions = [str(p) for pattern in getattr(args, "missions", []) for p in sorted(REPO.glob(pattern))]
        argv = [args.command, *missions] if args.command == "validate" else words
        assert main(argv) == 0
        out = capsys.readouterr().out
        if args.command == "schema":
            json.loads(out)
