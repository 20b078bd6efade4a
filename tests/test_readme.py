"""The README a newcomer reads first: at most 200 lines, no issue numbers (nor in docs/), and every
shell command in its code blocks runs as written as far as can be checked without running it: an
existing command, its options, shipped names and files that exist or that an earlier command
writes; the table of commands is complete and its default output folders are the commands' own."""

from __future__ import annotations

import importlib.util
import re
import shlex
from fnmatch import fnmatch
from pathlib import Path

import click
import pytest

from uvms.orchestration.cli import cli

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SHIPPED = ({p.stem for p in (ROOT / "controller" / "scenarios").glob("*.toml")}
           | {p.stem for p in (ROOT / "plant" / "vehicles").glob("*.toml")})
PATH_LIKE = re.compile(r"/|\.(toml|fmu|ssd|ssp|png|xml|md|gif|mp4|json)$")
NAMED = {"--plant", "--scenario", "--vehicle", "--controller"}  # options whose value may be a shipped name


IGNORED = [p.strip() for p in (ROOT / ".gitignore").read_text().splitlines() if p.strip() and not p.startswith("#")]


def in_repository(path: str) -> bool:
    """A file of the checkout, not something a command wrote (results/, fmus/dist/, *.fmu: .gitignore)."""
    parts = Path(path).parts
    for k in range(1, len(parts) + 1):
        folder, name = "/".join(parts[:k]), parts[k - 1]
        for pattern in IGNORED:
            if fnmatch(name, pattern) or (pattern.endswith("/") and fnmatch(folder, pattern.rstrip("/"))):
                return False
    return (ROOT / path).exists()


def shell_lines(text: str) -> list[list[str]]:
    """The commands of the ```sh blocks, split as the shell would (comments dropped)."""
    lines = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            words = shlex.split(line, comments=True)
            if words:
                lines.append(words)
    return lines


def command_of(words: list[str]) -> tuple[click.Command, list[str]]:
    """The click command a ``uvms-cosim ...`` line calls, and the words after its name."""
    cmd, rest = cli, words[1:]
    while isinstance(cmd, click.Group):
        assert rest and rest[0] in cmd.commands, f"{' '.join(words)}: no command {rest[:1]}"
        cmd, rest = cmd.commands[rest[0]], rest[1:]
    return cmd, rest


def out_folders(cmd: click.Command, given: dict[str, str]) -> list[str]:
    """The folders or files a command writes: its --out / -o value, else the option's default."""
    outs = []
    for p in cmd.params:
        if isinstance(p, click.Option) and {"--out", "--output"} & set(p.opts):
            value = given.get(p.name) or (p.default if isinstance(p.default, str) else None)
            if value:
                outs.append(value)
    return outs


def check_line(words: list[str], made: list[str]) -> None:
    """One shell line: what it names exists, or an earlier line makes it; what it writes is added to ``made``."""
    line = " ".join(words)

    def exists(path: str) -> bool:
        return in_repository(path) or any(path == m or path.startswith(m.rstrip("/") + "/") for m in made)

    if words[0] == "make":
        targets = set(re.findall(r"^([a-z]+):", (ROOT / "Makefile").read_text(), flags=re.M))
        assert set(words[1:]) <= targets, f"{line}: no such make target"
        return
    if words[0] == "cp":
        assert in_repository(words[1]), f"{line}: {words[1]} does not exist"
        made.append(words[2])
        return
    if words[0] == "python":  # `python -m MODULE ...` or `python SCRIPT ...` of the repository
        if words[1] == "-m":
            assert importlib.util.find_spec(words[2]) is not None, f"{line}: no module {words[2]}"
            args = words[3:]
        else:
            assert in_repository(words[1]), f"{line}: {words[1]} does not exist"
            args = words[2:]
        for k, word in enumerate(args):  # what a -d/-o names or a path not there yet: written by the line
            if args[k - 1] in ("-d", "-o", "--out") if k else False:
                made.append(word)
            elif PATH_LIKE.search(word) and not exists(word):
                made.append(word)
        return
    assert words[0] == "uvms-cosim", f"{line}: a README command is uvms-cosim, make, cp or python"
    cmd, rest = command_of(words)
    options = {o: p for p in cmd.params if isinstance(p, click.Option) for o in p.opts}
    arguments = [p for p in cmd.params if isinstance(p, click.Argument)]
    given, positional, k = {}, [], 0
    while k < len(rest):
        word = rest[k]
        if word.startswith("-"):
            assert word in options, f"{line}: {cmd.name} has no option {word}"
            p = options[word]
            if not p.is_flag:
                k += 1
                value = rest[k]
                given[p.name] = value
                if PATH_LIKE.search(value) and not {"--out", "--output"} & set(p.opts):
                    assert exists(value), f"{line}: {value} does not exist and no earlier command writes it"
                elif word in NAMED and not PATH_LIKE.search(value):
                    assert value in SHIPPED, f"{line}: {value} is not a shipped vehicle or scenario"
        else:
            positional.append(word)
        k += 1
    assert len(positional) <= len(arguments), f"{line}: {len(positional)} arguments, {cmd.name} takes {len(arguments)}"
    for word in positional:
        if PATH_LIKE.search(word):
            assert exists(word), f"{line}: {word} does not exist and no earlier command writes it"
        else:
            assert word in SHIPPED, f"{line}: {word} is neither a file nor a shipped vehicle or scenario"
    made.extend(out_folders(cmd, given))


def test_the_readme_is_short_and_cites_no_issue():
    assert len(README.splitlines()) <= 200
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        found = re.findall(r".{0,30}#\d+.{0,10}", path.read_text())
        assert not found, f"{path.name}: issue numbers {found}"


def test_every_command_in_the_readme_names_an_existing_command_option_and_file():
    lines = shell_lines(README)
    assert len(lines) > 20
    made: list[str] = []
    for words in lines:
        check_line(words, made)


@pytest.mark.parametrize("line, reason", [
    ("uvms-cosim simualte paper", "no command"),
    ("uvms-cosim simulate paper --stpo 3", "has no option --stpo"),
    ("uvms-cosim simulate papr", "neither a file nor a shipped"),
    ("uvms-cosim plot results/nowhere", "does not exist"),
    ("uvms-cosim validate fmus/dist/UVMSPlant_aiauv.fmu", "does not exist"),  # no build before it
    ("make tset", "no such make target"),
])
def test_the_check_catches_a_wrong_command(line, reason):
    with pytest.raises(AssertionError, match=reason):
        check_line(shlex.split(line), [])


def test_the_table_of_commands_is_complete_and_its_default_outputs_are_the_commands_own():
    rows = [[c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]] for line in README.splitlines()
            if line.startswith("| `")]
    assert rows
    listed = set()
    for names, _, output in rows:
        listed.update(re.findall(r"`([a-z0-9-]+)", names))
        words = names.strip("`").split()
        cmd = cli.commands[words[0]]
        if isinstance(cmd, click.Group):
            cmd = cmd.commands[words[1].split("\\|")[0]]
        output = output.strip().strip("`")
        outs = [p for p in cmd.params if isinstance(p, click.Option) and {"--out", "--output"} & set(p.opts)]
        if output == "printed":
            assert not any(isinstance(p.default, str) for p in outs), names
        elif output == "DIR":
            assert any(isinstance(p, click.Argument) and p.name == "folder" for p in cmd.params), names
        elif isinstance(outs[0].default, str):
            assert output == outs[0].default, f"{names}: the README says {output}, the command {outs[0].default}"
        else:
            assert f"default: {output}" in (outs[0].help or ""), f"{names}: {output} is not the documented default"
    assert listed >= set(cli.commands), f"commands missing from the table: {set(cli.commands) - listed}"


def test_the_links_of_the_readme_and_docs_resolve():
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#]+)\)", page.read_text()):
            if "://" not in target:
                assert (page.parent / target).exists(), f"{page.name}: {target}"


def test_the_quick_commands_of_the_own_vehicle_job_run_as_written(tmp_path, monkeypatch, capsys):
    """The README's own-vehicle block up to the run: cp, vehicle check, vehicle draw, from a folder
    holding the files they name (the runs themselves are the scenario tests' business)."""
    from uvms.orchestration.cli import main

    block = re.search(r"## Use your own vehicle, plant or system\n.*?```sh\n(.*?)```", README, flags=re.S).group(1)
    lines = [words for words in (shlex.split(line, comments=True) for line in block.splitlines()) if words]
    monkeypatch.chdir(ROOT)  # the README's paths are the repository's; what they write goes to tmp_path
    ran = 0
    for words in lines:
        if words[:2] == ["uvms-cosim", "vehicle"]:
            if "-o" in words:
                words[words.index("-o") + 1] = str(tmp_path / "my-rov.png")
            assert main(words[1:]) == 0, " ".join(words)
            ran += 1
    assert ran == 2 and (tmp_path / "my-rov.png").stat().st_size > 10_000
    assert "ok: " in capsys.readouterr().out
