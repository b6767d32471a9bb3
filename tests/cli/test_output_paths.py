"""Output paths that are an input or another output (gaitfix/io/outputs.py, gaitfix/cli/paths.py): exit 2 first.

Every output option of every command is aimed at every input it reads (the pattern, the robot config, its
URDF, a mesh the URDF names) and at the other outputs, through every spelling: the same string, ``./``,
``dir/..``, absolute, a symlink, a hard link, a symlinked folder. The command must exit 2 with one line
naming both options, before any work: ``load_robot`` and ``read_pattern`` are replaced by a sentinel that
would show in the output had the command gone on.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from robots import BIPED130_DIR, PATTERNS

from gaitfix.cli import cli
from gaitfix.cli.paths import urdf_inputs
from gaitfix.errors import InputError
from gaitfix.io.outputs import Use, check_outputs, identity

CFG = "robot/biped130.toml"
URDF = "robot/biped130.urdf"
MESH = "robot/meshes/foot.stl"
PATTERN = "w.csv"
VICTIMS = {"PATTERN": PATTERN, "--robot": CFG, "URDF": URDF, "mesh": MESH}
REACHED = "the command went on past its path checks"


@pytest.fixture
def world(tmp_path, monkeypatch):
    """tmp_path as the current folder: w.csv, robot/ (config, URDF naming meshes/foot.stl, the mesh);
    load_robot and read_pattern raise :data:`REACHED`."""
    monkeypatch.chdir(tmp_path)
    shutil.copy(PATTERNS / "biped130_walk_4kmh.csv", PATTERN)
    shutil.copytree(BIPED130_DIR, "robot")
    urdf = Path(URDF).read_text()
    Path(URDF).write_text(urdf.replace('<link name="torso">', '<link name="torso">\n    <visual><geometry>'
                                       '<mesh filename="meshes/foot.stl"/></geometry></visual>', 1))
    Path(MESH).parent.mkdir()
    Path(MESH).write_text("solid foot\nendsolid foot\n")

    def reached(*args, **kwargs):
        raise InputError(REACHED)
    import gaitfix.io
    import gaitfix.model

    monkeypatch.setattr(gaitfix.model, "load_robot", reached)
    monkeypatch.setattr(gaitfix.io, "read_pattern", reached)
    return tmp_path


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


# -- spellings of an existing file ------------------------------------------------------------------
def spell(path: str, how: str, root: Path) -> str:
    """Another name of the existing file ``path`` (relative to the current folder ``root``)."""
    if how == "same":
        return path
    if how == "dot":
        return f"./{path}"
    if how == "dotdot":
        return f"robot/../{path}"
    if how == "absolute":
        return str(root / path)
    folder = root / f"{how}-{len(list(root.glob(how + '-*')))}"
    folder.mkdir()
    alias = folder / Path(path).name
    if how == "symlink":
        alias.symlink_to(root / path)
    else:
        os.link(path, alias)
    return str(alias.relative_to(root))


SPELLINGS = ["same", "dot", "dotdot", "absolute", "symlink", "hardlink"]


def aimed(victim: str, name: str, root: Path) -> str:
    """A new folder holding ``name`` as a symlink to ``victim`` (for options naming a folder)."""
    folder = root / f"aimed-{len(list(root.glob('aimed-*')))}"
    folder.mkdir()
    (folder / name).symlink_to(root / victim)
    return str(folder.relative_to(root))


# Per command: its arguments before the output options, the inputs it reads, and per output option how to
# aim it at an existing file (file options: the file's spelling; folder options: a folder of symlinks).
COMMANDS = {
    "report": (["report", PATTERN, "--robot", CFG], list(VICTIMS)),
    "replay": (["replay", PATTERN, "--robot", CFG], list(VICTIMS)),
    "compensate": (["compensate", PATTERN, "--robot", CFG], list(VICTIMS)),
    "convert": (["convert", PATTERN], ["PATTERN"]),
    "generate walk": (["generate", "walk", "--robot", CFG, "--speed", "2", "--steps", "2"], ["--robot", "URDF", "mesh"]),
    "generate run": (["generate", "run", "--robot", CFG, "--speed", "6", "--steps", "2"], ["--robot", "URDF", "mesh"]),
    "init-robot": (["init-robot", URDF, "--force"], ["URDF", "mesh"]),
}
FILE_OPTIONS = {"report": ["--json", "--html"], "replay": ["--json", "--video"],
                "compensate": ["-o", "--report", "--html"], "convert": ["TARGET"],
                "generate walk": ["-o"], "generate run": ["-o"], "init-robot": ["-o"]}
FOLDER_OPTIONS = {"report": {"--plots": "zmp_top.png"}, "replay": {"--plots": "replay_contact.png"},
                  "compensate": {"--plots": "models.png", "--out-dir": "w.csv", "--out-dir report": "w.report.json"}}
INPUT_NAMES = {"PATTERN": ("PATTERN", "INPUT", "SOURCE"), "--robot": ("--robot",), "URDF": ("--robot's URDF", "URDF"),
               "mesh": ("--robot's mesh", "URDF's mesh")}


def command_line(command: str, option: str, value: str) -> list[str]:
    """The command with ``option value`` (compensate: -o o.csv unless -o or --out-dir is that option)."""
    base = list(COMMANDS[command][0])
    if option == "TARGET":
        return base + [value]
    flag = option.split()[0]
    if command == "compensate" and flag not in ("-o", "--out-dir"):
        base += ["-o", "o.csv"]
    if command == "init-robot" and flag != "-o":
        base += ["-o", "o.toml"]
    return base + [flag, value]


def assert_refused(result, option: str, victim_names, path_text: str):
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1 and REACHED not in result.stderr, result.stderr
    line = result.stderr.strip()
    assert line.startswith(f"gaitfix: {option.split()[0]} ") and path_text in line, line
    assert any(f" would replace the input {name} " in line for name in victim_names), line


FILE_CASES = [(c, o, v, s) for c, (_, victims) in COMMANDS.items() for o in FILE_OPTIONS[c] for v in victims
              for s in SPELLINGS]


@pytest.mark.slow
@pytest.mark.parametrize("command, option, victim, how", FILE_CASES)
def test_a_file_output_aimed_at_an_input_is_refused(world, command, option, victim, how):
    before = {path: path.read_bytes() for path in world.rglob("*") if path.is_file()}
    value = spell(VICTIMS[victim], how, world)
    result = run(*command_line(command, option, value))
    assert_refused(result, option if option != "TARGET" else "TARGET", INPUT_NAMES[victim], value)
    assert all(path.read_bytes() == data for path, data in before.items())


FOLDER_CASES = [(c, o, v) for c, options in FOLDER_OPTIONS.items() for o in options for v in COMMANDS[c][1]]


@pytest.mark.parametrize("command, option, victim", FOLDER_CASES)
def test_a_folder_output_with_an_input_inside_is_refused(world, command, option, victim):
    folder = aimed(VICTIMS[victim], FOLDER_OPTIONS[command][option], world)
    result = run(*command_line(command, option, folder))
    assert_refused(result, option, INPUT_NAMES[victim], f"{folder}/{FOLDER_OPTIONS[command][option]}")


@pytest.mark.parametrize("victim", list(VICTIMS))
def test_one_html_per_input_aimed_at_an_input_is_refused(world, victim):
    shutil.copy(PATTERN, "v.csv")
    folder = aimed(VICTIMS[victim], "r.v.csv.html", world)
    result = run("compensate", PATTERN, "v.csv", "--robot", CFG, "--out-dir", "out", "--html", f"{folder}/r.html")
    assert_refused(result, "--html", INPUT_NAMES[victim], f"{folder}/r.v.csv.html")


# -- outputs against each other --------------------------------------------------------------------
def other_spellings(root: Path) -> dict[str, tuple[str, str]]:
    """Pairs of spellings of one file that does not exist yet, out/x (out/ exists, alias/ links to it)."""
    (root / "out").mkdir(exist_ok=True)
    if not (root / "alias").exists():
        (root / "alias").symlink_to(root / "out")
    return {"same": ("out/x", "out/x"), "dot": ("out/x", "./out/x"), "dotdot": ("out/x", "robot/../out/x"),
            "absolute": ("out/x", str(root / "out" / "x")), "symlinked folder": ("out/x", "alias/x"),
            "double slash": ("out/x", "out//x")}


PAIRS = {  # command -> pairs of file options that may not be the same file
    "report": [("--json", "--html")],
    "replay": [("--json", "--video")],
    "compensate": [("-o", "--report"), ("-o", "--html"), ("--report", "--html")],
}
PAIR_CASES = [(c, a, b, s) for c, pairs in PAIRS.items() for a, b in pairs
              for s in ("same", "dot", "dotdot", "absolute", "symlinked folder", "double slash")]


@pytest.mark.slow
@pytest.mark.parametrize("command, first, second, how", PAIR_CASES)
def test_two_file_outputs_on_one_path_are_refused(world, command, first, second, how):
    one, other = other_spellings(world)[how]
    args = list(COMMANDS[command][0]) + [first, one, second, other]
    if command == "compensate" and "-o" not in (first, second):
        args += ["-o", "o.csv"]
    result = run(*args)
    assert result.exit_code == 2 and result.stderr.count("\n") == 1, result.output
    line = result.stderr.strip()
    assert f"{first} {one}" in line and f"{second} {other}" in line and "are the same file" in line, line
    assert not (world / "out" / "x").exists()


def test_an_existing_output_and_its_hard_link_are_refused(world):
    Path("old.json").write_text("{}")
    os.link("old.json", "same.json")
    result = run("report", PATTERN, "--robot", CFG, "--json", "old.json", "--html", "same.json")
    assert result.exit_code == 2 and "--html same.json and --json old.json are the same file" in result.stderr


@pytest.mark.parametrize("command, plot, other", [
    ("report", "zmp_error.png", "--json"), ("report", "moment_force.png", "--html"),
    ("replay", "replay_zmp.png", "--json"), ("replay", "replay_contact.png", "--video"),
    ("compensate", "zmp_top.png", "--report"), ("compensate", "models.png", "--html"), ("compensate", "zmp_error.png", "-o"),
])
def test_a_plot_file_and_another_output_on_one_path_are_refused(world, command, plot, other):
    args = list(COMMANDS[command][0]) + ["--plots", "p", other, f"./p/{plot}"]
    if command == "compensate" and other != "-o":
        args += ["-o", "o.csv"]
    result = run(*args)
    assert result.exit_code == 2 and f"p/{plot}" in result.stderr and "are the same file" in result.stderr
    assert "--plots" in result.stderr and other in result.stderr


@pytest.mark.parametrize("option", ["--report", "--html"])
def test_batch_outputs_on_the_out_dir_pattern_are_refused(world, option):
    result = run("compensate", PATTERN, "--robot", CFG, "--out-dir", "out", option, "out/w.csv")
    assert result.exit_code == 2
    assert f"{option} out/w.csv and --out-dir out/w.csv are the same file" in result.stderr


def test_batch_plots_of_two_inputs_do_not_collide_with_each_other(world):
    Path("b").mkdir()
    shutil.copy(PATTERN, "b/v.csv")
    result = run("compensate", PATTERN, "b/v.csv", "--robot", CFG, "--out-dir", "out", "--plots", "p", "--html", "h.html")
    assert result.exit_code == 2 and result.stderr == f"gaitfix: {REACHED}\n"


# -- no false alarm --------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("args", [
    ["report", PATTERN, "--robot", CFG, "--json", "out/w.csv", "--html", "robot/other.html", "--plots", "robot"],
    ["compensate", PATTERN, "--robot", CFG, "-o", "out/w.csv", "--report", "out/w.report.json", "--plots", "out"],
    ["compensate", PATTERN, "--robot", CFG, "--out-dir", "out", "--plots", "out", "--html", "out/w.html"],
    ["replay", PATTERN, "--robot", CFG, "--json", "meshes/foot.stl", "--plots", "meshes"],  # not the mesh: another folder
    ["generate", "walk", "--robot", CFG, "--speed", "2", "--steps", "2", "-o", "robot/w.csv"],
    ["init-robot", URDF, "-o", "robot/meshes/biped130.toml"],
])
def test_distinct_paths_with_the_same_names_go_on(world, args):
    result = run(*args)
    assert result.stderr == f"gaitfix: {REACHED}\n" or "init-robot" in args, result.output
    if "init-robot" in args:  # init-robot does not load through load_robot: it ran and wrote its config
        assert result.exit_code == 0 and Path("robot/meshes/biped130.toml").is_file()


def test_convert_to_a_distinct_file_goes_on(world):
    result = run("convert", PATTERN, "out/w.mcap")
    assert result.stderr == f"gaitfix: {REACHED}\n"


# -- the files of a robot ----------------------------------------------------------------------------
def test_urdf_inputs_resolve_relative_and_package_meshes(tmp_path):
    (tmp_path / "pkg" / "meshes").mkdir(parents=True)
    (tmp_path / "pkg" / "meshes" / "a.stl").write_text("")
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "b.dae").write_text("")
    urdf = tmp_path / "robot" / "r.urdf"
    urdf.write_text('<robot name="r"><link name="a"><visual><geometry><mesh filename="package://pkg/meshes/a.stl"/>'
                    '</geometry></visual><collision><geometry><mesh filename="b.dae"/></geometry></collision>'
                    '<visual><geometry><mesh filename="missing.stl"/></geometry></visual></link></robot>')
    uses = urdf_inputs(urdf, "URDF", "mesh", [tmp_path])
    assert [(u.option, Path(u.path).resolve()) for u in uses] == [
        ("URDF", urdf.resolve()), ("mesh", (tmp_path / "robot" / "b.dae").resolve()),
        ("mesh", (tmp_path / "pkg" / "meshes" / "a.stl").resolve())]


def test_an_unparsable_urdf_is_only_itself(tmp_path):
    (tmp_path / "r.urdf").write_text("<robot")
    assert urdf_inputs(tmp_path / "r.urdf", "URDF", "mesh") == [Use("URDF", tmp_path / "r.urdf")]


# -- identity under any spelling (hypothesis) ----------------------------------------------------------
@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """root/a/b/file (a file), root/a/b/new (missing), root/link-a -> a, root/a/b/hard (hard link of file)."""
    root = tmp_path_factory.mktemp("tree")
    (root / "a" / "b").mkdir(parents=True)
    (root / "a" / "b" / "file").write_text("x")
    (root / "link-a").symlink_to(root / "a")
    os.link(root / "a" / "b" / "file", root / "a" / "b" / "hard")
    return root


def respell(root: Path, parts: list[str], moves: list[int]) -> str:
    """``parts`` under ``root`` spelled with the moves: 0 ``./``, 1 a ``a/..`` detour, 2 the symlinked
    folder for ``a``, 3 a doubled slash, applied at successive components."""
    out = [str(root)]
    for i, part in enumerate(parts):
        move = moves[i] if i < len(moves) else -1
        if move == 0:
            out.append(".")
        elif move == 1 and i < len(parts) - 1:  # through folders only (the kernel does not resolve file/..)
            out += [part, ".."]
        elif move == 2 and part == "a":
            part = "link-a"
        elif move == 3:
            out.append("")
        out.append(part)
    return "/".join(out)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(["file", "hard", "new"]), moves=st.lists(st.integers(0, 3), max_size=3),
       relative=st.booleans())
def test_every_spelling_of_a_path_is_the_same_file(tree, name, moves, relative):
    spelled = respell(tree, ["a", "b", name], moves)
    if relative:
        spelled = os.path.relpath(spelled, os.getcwd()) if not moves or moves[0] != 3 else spelled
    canonical = tree / "a" / "b" / ("file" if name == "hard" else name)
    assert identity(spelled) == identity(canonical)
    with pytest.raises(InputError, match="same file"):
        check_outputs([], [Use("--a", canonical), Use("--b", spelled)])
    check_outputs([], [Use("--a", tree / "a" / "other"), Use("--b", spelled)])  # another name: fine
