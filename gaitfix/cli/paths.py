"""The files a command reads and writes, for :func:`gaitfix.io.outputs.check_outputs` before any work.

The commands list their inputs with :func:`robot_inputs` / :func:`urdf_inputs`
(the config, the URDF it names and every mesh file the URDF references) and
their outputs with :func:`plot_outputs` for a ``--plots`` folder, then call
:func:`check_outputs`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from gaitfix.io.outputs import Use, check_outputs

__all__ = ["Use", "check_outputs", "given", "plot_outputs", "robot_inputs", "urdf_inputs"]


def urdf_inputs(urdf: str | os.PathLike, option: str, mesh_option: str, package_dirs: Iterable[Path] = ()) -> list[Use]:
    """The URDF (named ``option``) and the mesh files it references (``mesh_option``; ``package://``
    resolved from ``package_dirs``, the URDF's ancestor folders and ROS_PACKAGE_PATH; relative ones from
    the URDF's folder).

    A URDF that is not a regular file (a FIFO would block the parse), cannot be parsed, or a mesh that
    cannot be found adds nothing: reading the robot reports it.
    """
    import xml.etree.ElementTree as ElementTree

    from gaitfix.errors import InputError
    from gaitfix.init_robot.soles import MeshResolver
    from gaitfix.io.inputs import open_regular

    uses = [Use(option, urdf)]
    try:
        with open_regular(urdf) as stream:
            meshes = {mesh.get("filename") for mesh in ElementTree.parse(stream).getroot().iter("mesh")}
    except (OSError, InputError, ElementTree.ParseError):
        return uses
    ros = tuple(Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d)
    resolver = MeshResolver(Path(urdf), (*package_dirs, *ros))
    for name in sorted(filter(None, meshes)):
        path = resolver.resolve(name)
        if path is not None:
            uses.append(Use(mesh_option, path))
    return uses


def robot_inputs(config_path: str | os.PathLike, option: str = "--robot") -> list[Use]:
    """The robot config, its URDF and the URDF's mesh files.

    Raises:
        ConfigError: The config cannot be read (as loading the robot would).
    """
    from gaitfix.model.config import load_config

    config = load_config(config_path)
    return [Use(option, config_path),
            *urdf_inputs(config.urdf, f"{option}'s URDF", f"{option}'s mesh", config.package_dirs)]


def given(*uses: tuple[str, str | os.PathLike | None]) -> list[Use]:
    """``Use(option, path)`` of each ``(option, path)`` whose path was given (not None)."""
    return [Use(option, path) for option, path in uses if path is not None]


def plot_outputs(option: str, folder: str | os.PathLike | None, names: Iterable[str]) -> list[Use]:
    """The PNG files a ``--plots folder`` writes (:func:`gaitfix.reporting.plots.plot_path` of each name)."""
    from gaitfix.reporting.plots import plot_path

    return [] if folder is None else [Use(option, plot_path(folder, name)) for name in names]
