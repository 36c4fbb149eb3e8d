"""Missions (paper, Sect. "User Specification" and "Assumptions"): from a YAML file to a
control problem.

- ``environment``: the environment LTS of a grid robot (motion, alert), from its capabilities;
- ``patterns``: Menghi et al.'s robotic mission specification patterns as formulas and monitors;
- ``registry``: each pattern a mission file may name, declared once (key, entry shape, kind,
  compile function, how explanations read it); the schema and the dispatch are generated from it;
- ``source``: the mission file as YAML with positions (libyaml, or the pure-Python parser for
  messages);
- ``schema``: the declared shapes of a mission file and their checks; ``messages``: the
  problems found as ``file:line:column: key.path: what and how to fix``;
- ``compiler``: the validated file compiled into a
  :class:`~assured.planning.game.problem.ControlProblem`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from assured._lazy import attach

if TYPE_CHECKING:
    from assured.planning.mission.compiler import Capabilities as Capabilities
    from assured.planning.mission.compiler import Mission as Mission
    from assured.planning.mission.compiler import load_mission as load_mission
    from assured.planning.mission.compiler import parse_mission as parse_mission
    from assured.planning.mission.environment import alert_lts as alert_lts
    from assured.planning.mission.environment import cell_of_action as cell_of_action
    from assured.planning.mission.environment import motion_lts as motion_lts
    from assured.planning.mission.environment import robot_environment as robot_environment
    from assured.planning.mission.patterns import CompiledPattern as CompiledPattern
    from assured.planning.mission.patterns import Condition as Condition
    from assured.planning.mission.patterns import Location as Location
    from assured.planning.mission.patterns import Region as Region
    from assured.planning.mission.registry import CATALOGUE as CATALOGUE
    from assured.planning.mission.registry import Entry as Entry
    from assured.planning.mission.registry import EntryContext as EntryContext
    from assured.planning.mission.registry import PatternSpec as PatternSpec
    from assured.planning.mission.registry import register as register

__getattr__, __dir__, __all__ = attach(__name__, {
    "environment": ["robot_environment", "motion_lts", "alert_lts", "cell_of_action"],
    "patterns": ["Region", "Location", "Condition", "CompiledPattern"],
    "registry": ["CATALOGUE", "PatternSpec", "Entry", "EntryContext", "register"],
    "compiler": ["Mission", "Capabilities", "load_mission", "parse_mission"],
})
