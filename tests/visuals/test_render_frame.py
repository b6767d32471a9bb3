"""docs/foxglove/render_frame.py: one frame drawn from an MCAP's own messages and URDF attachment."""

from __future__ import annotations

import ast
import subprocess
import sys

from robots import ROOT

from gaitfix.visuals.channels import write_visual_pattern

SCRIPT = ROOT / "docs" / "foxglove" / "render_frame.py"


def test_script_reads_the_file_alone():
    tree = ast.parse(SCRIPT.read_text())
    imported = {alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert "gaitfix" not in imported


def test_renders_a_frame(biped130, walk_pattern, tmp_path):
    path = tmp_path / "walk.mcap"
    write_visual_pattern(walk_pattern.rows(0, 600), path, biped130)
    png = tmp_path / "frame.png"
    subprocess.run([sys.executable, str(SCRIPT), str(path), "--time", "2.0", "-o", str(png)], check=True, cwd=tmp_path)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
