"""Shell completion (docs/cli.md): the generated bash script completes
subcommands and options in a real bash; the zsh script names them all."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from reparto.framework.cli import main, make_parser

pytest.importorskip("shtab")


def script(capsys, shell: str) -> str:
    assert main(["completion", shell]) == 0
    return capsys.readouterr().out


def bash_complete(script_text: str, words: list[str], tmp_path) -> list[str]:
    """COMPREPLY of bash for the command line ``words`` (the last one being typed)."""
    path = tmp_path / "reparto.bash"
    path.write_text(script_text)
    line = " ".join(words)
    prog = (
        f'source {path}\nCOMP_WORDS=({line}); COMP_CWORD={len(words) - 1}; COMP_LINE="{line}"; '
        f'COMP_POINT={len(line)}\n_shtab_reparto reparto "{words[-1]}" "{words[-2]}"\n'
        'printf "%s\\n" "${COMPREPLY[@]}"\n'
    )
    res = subprocess.run(["bash", "-c", prog], capture_output=True, text=True, timeout=30)
    assert res.returncode == 0, res.stderr
    return res.stdout.split()


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_bash_completes_subcommands_and_options(capsys, tmp_path):
    text = script(capsys, "bash")
    assert bash_complete(text, ["reparto", "va"], tmp_path) == ["validate"]
    assert set(bash_complete(text, ["reparto", "re"], tmp_path)) == {"replay", "report"}
    assert "--at" in bash_complete(text, ["reparto", "replay", "--"], tmp_path)
    assert set(bash_complete(text, ["reparto", "show", "x.yaml", "--format", ""], tmp_path)) == {"ascii", "dot", "png"}


def test_zsh_script_knows_every_subcommand(capsys):
    text = script(capsys, "zsh")
    assert text.startswith("#compdef reparto")
    commands = next(a for a in make_parser()._actions if a.dest == "command").choices
    listed = text.split("_shtab_reparto_commands() {", 1)[1].split("}", 1)[0]
    assert {line.strip().split(":", 1)[0] for line in listed.splitlines() if ":'" in line} == set(commands)
    if shutil.which("zsh"):
        res = subprocess.run(["zsh", "-n"], input=text, capture_output=True, text=True, timeout=30)
        assert res.returncode == 0, res.stderr
