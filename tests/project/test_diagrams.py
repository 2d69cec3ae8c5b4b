"""The exported diagram graphs in diagrams/ are current artefacts of the builder."""

import re
from dataclasses import replace
from pathlib import Path

import pytest

from wl_drake.analysis import export_diagram
from wl_drake.planning import plan_cycle
from wl_drake.sim import CycleSettings
from wl_drake.site import load_scenario

pytestmark = pytest.mark.unit

DIAGRAMS = Path(__file__).resolve().parents[2] / "diagrams"
NAMES = ("trajectory_source", "tracker", "speed_controller", "plant", "state_logger", "command_logger")
PORTS = ("plan", "v_ref", "traction_cmd", "articulation_rate_cmd", "state", "speed")


@pytest.mark.parametrize("controller", ["lpv", "lti", "nl"])
def test_exported_default_diagram_names_subsystems_and_ports(controller):
    dot = (DIAGRAMS / f"loading_cycle_{controller}_kinematic.dot").read_text()
    for name in NAMES + PORTS:
        assert name in dot, f"{name} missing from the exported {controller} diagram"


def test_cli_diagram_export_matches_the_builder(tmp_path):
    s = load_scenario()
    small = replace(s, obstacles=[], planner=replace(s.planner, N=50, Ts=0.4))  # a reduced, fast plan
    plan = plan_cycle(small)
    paths = export_diagram(small, plan, controller="lpv", plant="kinematic", settings=CycleSettings(), out=tmp_path)
    text = paths[0].read_text()
    for name in NAMES:
        assert name in text


_SYSTEM_ID = re.compile(r"(?<=digraph _)\d+|(?<=cluster)\d+|(?<=clusters)\d+|(?<=\bs)\d+")


def _normalised(dot: str) -> list[str]:
    """The graph's lines without what changes from run to run: system ids (a process-wide counter)
    replaced by their rank, and the edge order."""
    rank = {n: str(i) for i, n in enumerate(sorted({int(m) for m in _SYSTEM_ID.findall(dot)}))}
    return sorted(_SYSTEM_ID.sub(lambda m: rank[int(m.group())], dot).splitlines())


@pytest.mark.parametrize("path", sorted(DIAGRAMS.glob("*.dot")), ids=lambda p: p.stem)
def test_committed_diagrams_are_current(tmp_path, path, default_scenario, default_plan):
    """Issue 15, item 18: `wl-drake diagram` rewrote the committed graphs with a 20-line diff."""
    _, controller, plant = path.stem.rsplit("_", 2)
    fresh = export_diagram(
        default_scenario, default_plan, controller=controller, plant=plant, settings=CycleSettings(), out=tmp_path
    )[0]
    assert _normalised(fresh.read_text()) == _normalised(path.read_text()), (
        f"{path.name} is stale: regenerate with `wl-drake diagram --controller {controller} --plant {plant} "
        f"--out diagrams`"
    )


@pytest.mark.parametrize("path", sorted(DIAGRAMS.glob("*.dot")), ids=lambda p: p.stem)
def test_committed_svgs_show_their_graphs_ports(path):
    """Each committed .svg is rendered from its .dot (`wl-drake diagram` writes both where Graphviz is
    installed): every port of the graph is drawn in it, at least as often (the .svg files were left stale for nine
    regenerations of the .dot files, 2026-12-23)."""
    ports = re.findall(r'PORT="[uy]\d+"[^>]*>([^<]+)</TD>', path.read_text())
    svg = path.with_suffix(".svg").read_text()
    drawn = re.findall(r">([^<>]+)</text>", svg)
    for name in sorted(set(ports)):
        assert drawn.count(name) >= ports.count(name), (
            f"{path.with_suffix('.svg').name} is stale ({name}): regenerate with Graphviz installed"
        )
