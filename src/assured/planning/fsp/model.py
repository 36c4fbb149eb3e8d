"""An FSP file as MTSA reads it, and the control problem of its ``controller`` definitions.

MTSA (the paper's tool) states a control problem as

    controllerSpec Spec = { safety = {..} assumption = {..} liveness = {..} controllable = {..} }
    controller ||C = (Plant)~{Spec}.

:meth:`FspModel.control_problem` builds the same problem for
:mod:`assured.planning.synthesis.pipeline`:

* the environment E is the composed plant with the spec's controllable actions; an ``ERROR``
  state of the plant (an explicit ``ERROR``, a property or ``ltl_property`` composed into it)
  is a state with no transitions, which the game treats as losing, as MTSA does;
* ``safety`` lists ``ltl_property`` names (their formulas go to ``ControlProblem.safety`` and are
  compiled by :func:`assured.planning.automata.monitors.compile_safety`) and ``property``
  processes (each
  becomes a :class:`~assured.planning.automata.automaton.Monitor` whose ERROR transitions are
  ``VIOLATION`` entries, in ``ControlProblem.monitors``);
* ``assumption`` and ``liveness`` list assertions (or fluents) whose formula ``p`` is boolean;
  MTSA reads each as ``[]<> p``, and so does ``ControlProblem``;
* the kind of definition and the items ``nonblocking`` and ``marking = {..}`` select the
  objective as MTSA does (:meth:`FspModel._objective`, ``docs/mtsa.md``): ``controller`` is
  MTSA's GR(1) synthesis, which reads liveness and assumptions only; ``heuristic`` with
  ``nonblocking`` and ``monolithicDirector`` are its directed synthesis of a non-blocking
  controller (:class:`~assured.planning.game.problem.ObjectiveKind`), where a state is marked
  when the action that reached it is a marking action;
* ``constraint C = f`` is a process that does not offer the actions that would violate ``f``:
  composed into the plant it restricts what the environment can do (an assumption that can
  never be broken, rather than a goal the controller must keep).

``heuristic ||C = ...`` (MTSA's on-the-fly synthesis) is solved on the whole game
(:meth:`FspModel.control_problem`) or on the fly (:meth:`FspModel.directed_problem`), and
``checkCompatibility ||C = ...`` gives the problem of a ``controller``; the caller decides what
to do with it (:attr:`ControllerDefinition.kind`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from assured import config
from assured.errors import InputError, SourceLocation
from assured.planning.automata.automaton import Monitor
from assured.planning.automata.lts import LTS
from assured.planning.automata.monitors import compile_safety
from assured.planning.fsp import nodes as n
from assured.planning.fsp.evaluate import MAX_EXPANSION, Context, suggest
from assured.planning.fsp.formulas import FormulaBuilder, fold
from assured.planning.fsp.processes import (
    Machine,
    ProcessCompiler,
    compose_machines,
    composition_order,
    environment_lts,
    property_monitor,
)
from assured.planning.fsp.syntax import parse_program
from assured.planning.game.problem import ControlProblem, ObjectiveKind
from assured.planning.logic.analysis import is_safety, is_state_formula
from assured.planning.logic.formula import FALSE, Atom, Fluent, Formula, Not, subformulas
from assured.textfile import read_text

if TYPE_CHECKING:
    from assured.planning.synthesis.directed import DirectedProblem

__all__ = ["ControllerDefinition", "FspModel", "load_fsp", "parse_fsp"]

#: The controllerSpec items assured reads.
SPEC_ITEMS = ("safety", "assumption", "liveness", "controllable", "nonblocking", "marking")
#: What MTSA's objectives that assured does not solve ask for, said when a spec uses one.
_MTSA_MEANING = {
    "buchi": "MTSA's 'buchi = {..}' lists Büchi goals, assertions to hold infinitely often with "
             "no environment assumption (synthesis for a Büchi objective); list them under "
             "'liveness' instead, which assured reads as []<> p under the assumptions given",
    "permissive": "MTSA's 'permissive' asks for the maximally permissive controller, which keeps "
                  "every controllable action that stays winning; assured synthesises one "
                  "controller (a strategy), so remove 'permissive'",
    "failure": "MTSA's 'failure = {..}' lists fluents that mark failed attempts, for synthesis "
               "in fallible domains (the goals are required only of runs in which the "
               "environment does not fail forever); assured does not solve it: state the "
               "fairness as an assumption (assumption = {..}) or model the failures in the plant",
}

#: MTSA's other controllerSpec items, recognised so that the error can name them.
_MTSA_ONLY_ITEMS = (
    "failure", "permissive", "exceptionHandling", "concurrencyFluents", "lazyness",
    "non_transient", "activityFluents", "reachability", "test_latency", "buchi", "disturbances",
    "comparison", "controlled_det",
)


@dataclass(frozen=True)
class ControllerDefinition:
    """``kind ||name = (plant)~{spec}.``: kind is controller, heuristic or checkCompatibility."""

    name: str
    kind: str
    spec: str
    modifiers: frozenset[str]
    where: SourceLocation


class FspModel:
    """The definitions of an FSP file, compiled on demand.

    Use :meth:`control_problem` for a ``controller`` definition, :meth:`lts` for any process,
    :attr:`fluents` and :attr:`asserts` for model checking. Processes are compiled when first
    needed and memoised; errors name the construct, its line and column.
    """

    def __init__(self, program: n.Program, *, max_states: int = config.MAX_GAME_STATES,
                 max_expansion: int = MAX_EXPANSION,
                 progress: Callable[[str, int], None] | None = None) -> None:
        self.program = program
        self.context = Context(program, max_expansion=max_expansion)
        self.formulas = FormulaBuilder(self.context)
        self.compiler = ProcessCompiler(self.context, self.formulas, max_states=max_states,
                                        controller=self._synthesised, progress=progress)
        self._controllers: dict[str, LTS] = {}
        self._check_declarations()

    def _check_declarations(self) -> None:
        """Evaluate every constant, range, set, fluent and formula now, so that a mistake in
        one is reported when the file is read (processes are compiled when first needed)."""
        ctx = self.context
        for name, const in ctx.consts.items():
            ctx.const(name, const.where)
        for name, span in ctx.ranges.items():
            ctx.range_named(name, span.where)
        for name, members in ctx.sets.items():
            ctx.set_named(name, members.where)
        self.formulas.fluents  # noqa: B018 - evaluated for its errors
        for name, assertion in ctx.assertions.items():
            self.formulas.assertion(name, (), assertion.where)

    # -- what the file defines --
    @property
    def source(self) -> str:
        return self.program.source

    @property
    def warnings(self) -> tuple[str, ...]:
        """What MTSA reads with a warning, found so far ("file:line:column: warning: ...")."""
        return tuple(self.context.warnings)

    @property
    def process_names(self) -> tuple[str, ...]:
        """Sequential and composite processes, ltl_property/constraint processes, controllers."""
        return tuple(self.context.processes)

    @property
    def controllers(self) -> tuple[ControllerDefinition, ...]:
        """Every ``controller``, ``heuristic`` and ``checkCompatibility`` definition, in order."""
        return tuple(
            ControllerDefinition(c.name, c.kind, c.spec, c.modifiers, c.where)
            for c in self.context.controllers.values()
        )

    @property
    def fluents(self) -> tuple[Fluent, ...]:
        """Every fluent, indexed fluents expanded (``F[1]`` is the fluent ``F.1``)."""
        return tuple(self.formulas.fluents.values())

    @cached_property
    def asserts(self) -> dict[str, Formula]:
        """The ``assert`` formulas (parameters at their defaults), for model checking."""
        return {
            name: self.formula(name)
            for name, definition in self.context.assertions.items() if definition.kind == "assert"
        }

    def formula(self, name: str, *args: int) -> Formula:
        """The formula of an ``assert``, ``ltl_property`` or ``constraint`` called with ``args``."""
        where = self.context.assertions[name].where if name in self.context.assertions else (
            self.program.where
        )
        return self.formulas.assertion(name, tuple(args), where)

    def lts(self, name: str, *args: int) -> LTS:
        """Process ``name`` (with ``args``) as an LTS; ERROR is a state without transitions.
        When a sequential process and a composite share the name, ``||name`` is the composite."""
        if name.startswith("||") and name[2:] in self.context.composites and not args:
            return environment_lts(self.compiler.composite(name[2:], self.program.where))
        return environment_lts(self.compiler.instance(name, tuple(args), self.program.where))

    def controller(self, name: str | None = None) -> ControllerDefinition:
        """The controller definition ``name``; by default the first one in the file."""
        definitions = self.controllers
        if not definitions:
            raise InputError(
                f"{self.source}: the file defines no controller; add one such as "
                "'controller ||C = (Plant)~{Spec}.'"
            )
        if name is None:
            return definitions[0]
        for definition in definitions:
            if definition.name == name:
                return definition
        names = ", ".join(d.name for d in definitions)
        raise InputError(
            f"{self.source}: no controller named {name}; the file defines {names}"
            f"{suggest(name, [d.name for d in definitions])}"
        )

    # -- the control problem --
    def control_problem(self, name: str | None = None) -> ControlProblem:
        """The control problem ``<E, G, L>`` of controller definition ``name`` (first if None)."""
        definition = self.context.controllers[self.controller(name).name]
        plant = compose_machines(self.compiler.items(definition.plant, {}),
                                 _plant_name(definition.plant),
                                 max_states=self.compiler.max_states)
        return self._problem(definition, plant)

    def directed_problem(self, name: str | None = None) -> DirectedProblem:
        """The problem of controller definition ``name`` with its plant left as components, for
        on-the-fly (directed) synthesis (:mod:`assured.planning.synthesis.directed`).

        The components are the processes of the plant's composition, composites opened where
        they rename, hide and minimise nothing (:meth:`ProcessCompiler.components`), in the
        order :func:`composition_order` gives. The problem is the one :meth:`control_problem`
        gives, but its environment has the plant's alphabet and controllable actions and no
        transitions.
        """
        from assured.planning.synthesis.directed import DirectedProblem, Plant

        definition = self.context.controllers[self.controller(name).name]
        parts = composition_order(self.compiler.components(definition.plant, {}))
        title = _plant_name(definition.plant)
        alphabet = tuple(dict.fromkeys(a for part in parts for a in part.alphabet))
        empty = np.zeros(0, dtype=np.int64)
        interface = Machine(LTS(alphabet, frozenset(), 1, empty, empty, empty, 0, title))
        problem = self._problem(definition, interface)
        environment = problem.environment
        plant = Plant(tuple(part.lts for part in parts), tuple(part.error for part in parts),
                      environment.actions, environment.controllable, title)
        return DirectedProblem(problem, plant)

    def _problem(self, definition: n.ControllerDef, plant: Machine) -> ControlProblem:
        ctx = self.context
        spec = ctx.specs.get(definition.spec)
        if spec is None:
            raise ctx.error(
                f"controller {definition.name} uses the controllerSpec {definition.spec}, which "
                f"is not defined{suggest(definition.spec, ctx.specs)}", definition.spec_where,
            )
        items = self._spec_items(spec)
        environment = self._environment(plant, spec, items)
        safety: list[Formula] = []
        monitors: list[Monitor] = []
        for entry, where in self._names(items.get("safety"), "safety"):
            formula, monitor = self._safety(entry, where)
            if formula is not None:
                safety.append(formula)
            if monitor is not None:
                monitors.append(monitor)
        assumptions = [self._recurrence(e, w, "assumption")
                       for e, w in self._names(items.get("assumption"), "assumption")]
        guarantees = [self._recurrence(e, w, "liveness")
                      for e, w in self._names(items.get("liveness"), "liveness")]
        environment = self._with_atoms(environment, [*safety, *guarantees, *assumptions])
        objective, marking, goals, assumed = self._objective(
            definition, spec, items, environment, tuple(guarantees), tuple(assumptions)
        )
        return ControlProblem(
            definition.name, environment, self.fluents, tuple(safety), goals, assumed,
            monitors=tuple(monitors), objective=objective, marking=marking,
        )

    def _objective(
        self, definition: n.ControllerDef, spec: n.SpecDef, items: Mapping[str, n.SpecItem],
        environment: LTS, guarantees: tuple[Formula, ...], assumptions: tuple[Formula, ...],
    ) -> tuple[ObjectiveKind, Formula | None, tuple[Formula, ...], tuple[Formula, ...]]:
        """``(objective, marking, guarantees, assumptions)`` as MTSA selects them.

        * ``controller`` and ``checkCompatibility`` (MTSA's GR(1) synthesis): GR(1) over
          liveness and assumptions; ``nonblocking`` only matters to MTSA for nondeterministic
          plants (which assured refuses) and ``marking`` is not read;
        * ``heuristic`` (MTSA's directed synthesis) needs exactly one of ``marking`` and
          ``liveness``. With ``marking``: at most one assumption, and ``nonblocking`` selects the
          non-blocking objective over the marked states (the assumption is not read); without
          ``nonblocking`` MTSA would run its GR(1)-like directed synthesis with no goal, which
          is refused here. With ``liveness``: ``nonblocking`` selects the non-blocking objective
          whose marked states are those where every liveness formula holds and every
          assumption fails (MTSA marks a composed state when all its goal automata are marked,
          and it builds one per liveness formula and one per negated assumption); without it,
          GR(1);
        * ``monolithicDirector``: the non-blocking objective over the marking (``nonblocking``
          or not); liveness and assumptions are refused, as MTSA does.

        A marking that names no action of the plant marks no state: the problem is then
        unrealizable, as in MTSA (no marked state is ever reached).
        """
        ctx = self.context
        marking = items.get("marking")
        kind = definition.kind
        where = definition.where
        if kind == "monolithicDirector":
            if guarantees or assumptions:
                raise ctx.error(
                    f"{kind} {definition.name} synthesises a non-blocking director for the "
                    f"marked states; MTSA refuses liveness and assumption items for it (the "
                    f"controllerSpec {spec.name} has them): use marking, or a controller or "
                    "heuristic definition for GR(1) goals", where,
                )
            return ObjectiveKind.NONBLOCKING, self._marked(marking, environment), (), ()
        if kind != "heuristic":
            return ObjectiveKind.GR1, None, guarantees, assumptions
        if (marking is None) == (not guarantees):
            raise ctx.error(
                f"heuristic {definition.name}: MTSA's directed synthesis needs exactly one of "
                f"marking and liveness, and the controllerSpec {spec.name} has "
                f"{'both' if marking is not None else 'neither'}", where,
            )
        nonblocking = "nonblocking" in items
        if marking is not None:
            if len(assumptions) > 1:
                raise ctx.error(
                    f"heuristic {definition.name}: MTSA's directed synthesis with a marking "
                    f"takes at most one assumption ({spec.name} has {len(assumptions)})", where,
                )
            if not nonblocking:
                raise ctx.error(
                    f"heuristic {definition.name}: a marking asks for a non-blocking controller; "
                    f"add 'nonblocking' to the controllerSpec {spec.name} (without it MTSA's "
                    "directed synthesis reads liveness goals, and there are none)", where,
                )
            return ObjectiveKind.NONBLOCKING, self._marked(marking, environment), (), ()
        if nonblocking:
            marked = fold([*guarantees, *(Not(a) for a in assumptions)], True, where)
            return ObjectiveKind.NONBLOCKING, marked, (), ()
        return ObjectiveKind.GR1, None, guarantees, assumptions

    def _spec_items(self, spec: n.SpecDef) -> dict[str, n.SpecItem]:
        ctx = self.context
        items: dict[str, n.SpecItem] = {}
        for item in spec.items:
            if item.key not in SPEC_ITEMS:
                if item.key in _MTSA_MEANING:
                    message = f"the controllerSpec item '{item.key}' is not supported: " + (
                        _MTSA_MEANING[item.key])
                elif item.key in _MTSA_ONLY_ITEMS:
                    message = (f"the controllerSpec item '{item.key}' (MTSA) is not supported; "
                               f"assured reads {', '.join(SPEC_ITEMS)}")
                else:
                    message = (f"unknown controllerSpec item '{item.key}'"
                               f"{suggest(item.key, SPEC_ITEMS)}; the items are "
                               f"{', '.join(SPEC_ITEMS)}")
                raise ctx.error(message, item.where)
            if item.key in items:
                raise ctx.error(f"the item '{item.key}' is given twice in {spec.name}",
                                item.where)
            if (item.value is None) != (item.key == "nonblocking"):
                raise ctx.error(
                    "'nonblocking' takes no value" if item.key == "nonblocking" else
                    f"'{item.key}' needs a value: {item.key} = {{...}}", item.where,
                )
            items[item.key] = item
        return items

    def _environment(self, plant: Machine, spec: n.SpecDef, items: Mapping[str, n.SpecItem]
                     ) -> LTS:
        ctx = self.context
        lts = environment_lts(plant)
        item = items.get("controllable")
        if (item is None or item.value is None) and "marking" in items:
            # MTSA: a spec with a marking and no controllable set controls nothing
            return LTS(lts.actions, frozenset(), lts.num_states, lts.src, lts.act, lts.dst,
                       lts.initial, lts.name, lts.state_names)
        if item is None or item.value is None:
            raise ctx.error(
                f"controllerSpec {spec.name} has no controllable set; add "
                "controllable = {...} (the actions the controller decides)", spec.where,
            )
        listed = ctx.actions(item.value, {})
        known = lts.action_index
        # MTSA sets often list every index combination (go[R][C]) although the plant never
        # offers some of them; those are dropped. A name no plant action has is a typo.
        # MTSA ignores the others, with a warning
        outside = [a for a in listed if a not in known]
        for action in _unknown_shapes(outside, lts.actions):
            ctx.warn(
                f"controllable action {action} is not an action of the plant {lts.name} "
                f"(misspelled or hidden?){suggest(action, known)}; as MTSA does, it is ignored",
                item.where,
            )
        controllable = [a for a in listed if a in known]
        return LTS(lts.actions, frozenset(controllable), lts.num_states, lts.src, lts.act,
                   lts.dst, lts.initial, lts.name, lts.state_names)

    def _with_atoms(self, environment: LTS, formulas: list[Formula]) -> LTS:
        """E with the actions the formulas name but E never offers (they never happen).

        An action whose family (``go.#.#``) E does not have at all is reported as a typo.
        """
        fluents = self.formulas.fluents
        known = environment.action_index
        shapes: set[str] | None = None  # the families of E's actions, when first needed
        missing: dict[str, None] = {}
        for formula in formulas:
            for node in subformulas(formula):
                if isinstance(node, Atom) and node.name not in fluents and node.name not in known:
                    if shapes is None:
                        shapes = {_shape(a) for a in known}
                    if _shape(node.name) not in shapes:
                        where = node.where or self.program.where
                        raise self.context.error(
                            f"the formula names the action {node.name}, which is neither an "
                            f"action of the plant {environment.name} nor a fluent"
                            f"{suggest(node.name, [*known, *fluents])}", where,
                        )
                    missing[node.name] = None
        if not missing:
            return environment
        return LTS((*environment.actions, *missing), environment.controllable,
                   environment.num_states, environment.src, environment.act, environment.dst,
                   environment.initial, environment.name, environment.state_names)

    def _names(self, item: n.SpecItem | None, key: str) -> list[tuple[str, SourceLocation]]:
        """The names listed by a spec item such as ``safety = {A, B}``."""
        if item is None or item.value is None:
            return []
        found: list[tuple[str, SourceLocation]] = []
        pending: list[n.SetExpr] = [item.value]
        while pending:
            expr = pending.pop(0)
            if isinstance(expr, n.SetName):
                found.append((expr.name, expr.where))
            elif (isinstance(expr, n.SetLabel) and len(expr.label.parts) == 1
                  and isinstance(expr.label.parts[0], n.SetPart)):
                pending.extend(expr.label.parts[0].elements)
            else:
                raise self.context.error(
                    f"'{key}' lists names of definitions, as in {key} = {{A, B}}", expr.where
                )
        return found

    def _safety(self, name: str, where: SourceLocation) -> tuple[Formula | None, Monitor | None]:
        ctx = self.context
        assertion = ctx.assertions.get(name)
        if assertion is not None:
            if assertion.kind == "constraint":
                raise ctx.error(
                    f"{name} is a constraint: it restricts the environment rather than "
                    f"stating a goal, so compose it into the plant (||Plant = (... || {name}))",
                    where,
                )
            formula = self.formulas.assertion(name, (), where)
            if not is_safety(formula):
                raise ctx.error(
                    f"safety entry {name} is not a safety formula: '{formula}' asks for "
                    "something to happen eventually; move it to liveness as []<> p", where,
                )
            if assertion.extension is not None:  # + {..}: its X counts these actions too
                return None, compile_safety(formula, self.formulas.fluents, name,
                                            alphabet=ctx.actions(assertion.extension, {}))
            return formula, None
        definition = ctx.processes.get(name)
        if isinstance(definition, n.ProcessDef):
            if "property" not in definition.modifiers:
                raise ctx.error(
                    f"safety entry {name} is a plain process; declare it as 'property {name} = "
                    "...' (the actions it does not offer are then violations) or compose it "
                    "into the plant", where,
                )
            machine = self.compiler.instance(name, (), where)
            if machine.error == machine.lts.initial:
                raise ctx.error(f"property {name} starts in ERROR, so it is always violated",
                                definition.where)
            return None, property_monitor(machine, name)
        known = [a for a, d in ctx.assertions.items() if d.kind != "constraint"] + [
            p for p, d in ctx.processes.items()
            if isinstance(d, n.ProcessDef) and "property" in d.modifiers
        ]
        raise ctx.error(
            f"unknown safety property {name}{suggest(name, known)}; safety lists ltl_property "
            "and property names", where,
        )

    def _recurrence(self, name: str, where: SourceLocation, key: str) -> Formula:
        ctx = self.context
        if name in self.formulas.fluents:
            return Atom(name, where=where)
        if name not in ctx.assertions:
            known = [*ctx.assertions, *self.formulas.fluents]
            raise ctx.error(
                f"unknown {key} entry {name}{suggest(name, known)}; {key} lists assertions "
                "(assert A = p, read as []<> p) or fluents", where,
            )
        formula = self.formulas.assertion(name, (), where)
        if not is_state_formula(formula):
            raise ctx.error(
                f"{key} entry {name} is '{formula}', which has temporal operators; MTSA reads "
                f"{key} entries as []<> p, so p must be a boolean combination of fluents and "
                "actions", where,
            )
        return formula

    def _marked(self, marking: n.SpecItem | None, environment: LTS) -> Formula:
        """The marked states: those reached by an action of ``marking`` that the plant has
        (``m1 || m2 || ..``; ``false`` when there is none)."""
        if marking is None or marking.value is None:
            return FALSE
        actions = [a for a in self.context.actions(marking.value, {})
                   if a in environment.action_index]
        return fold([Atom(a, where=marking.where) for a in actions], False, marking.where)

    def _synthesised(self, name: str) -> LTS:
        """The controller ``name`` synthesised, for use inside a composition."""
        if name not in self._controllers:
            from assured.planning.synthesis.pipeline import synthesize

            problem = self.control_problem(name)
            result = synthesize(problem, controller_name=name)
            if result.controller is None:
                definition = self.context.controllers[name]
                raise self.context.error(
                    f"controller {name} is composed here but its problem is unrealizable, so "
                    "there is no controller to compose", definition.where,
                )
            self._controllers[name] = result.controller
        return self._controllers[name]


#: a part of a dotted label made of digits only (labels are ASCII, see the grammar)
_NUMBER_PART = re.compile(r"(?<![^.])[0-9]+(?![^.])")


def _shape(action: str) -> str:
    """``go.1.2`` -> ``go.#.#``: the family of an indexed action (one regular expression
    substitution, O(length))."""
    return _NUMBER_PART.sub("#", action)


def _unknown_shapes(actions: Sequence[str], plant: Sequence[str]) -> list[str]:
    """The actions whose shape (:func:`_shape`) no plant action has. Only the plant actions
    with the first name of a wanted shape are looked at, and the search stops once every shape
    was seen: O(len(plant)) string splits at worst, few substitutions."""
    wanted = {_shape(a) for a in actions}
    heads = {shape.split(".", 1)[0] for shape in wanted}
    missing = set(wanted)
    for action in plant:
        if not missing:
            break
        if action.split(".", 1)[0] in heads:
            missing.discard(_shape(action))
    return [a for a in actions if _shape(a) in missing]


def _plant_name(plant: n.ParList | n.ParReference) -> str:
    if isinstance(plant, n.ParReference):
        return plant.name
    names = [i.atom.name for i in plant.items
             if isinstance(i, n.ParUnit) and isinstance(i.atom, n.ParReference)]
    return names[0] if len(plant.items) == 1 and names else "||".join(names) or "Plant"


def parse_fsp(text: str, source: str = "<fsp>", *, max_states: int = config.MAX_GAME_STATES,
              max_expansion: int = MAX_EXPANSION,
              progress: Callable[[str, int], None] | None = None) -> FspModel:
    """Read FSP text; ``source`` names it in error messages.

    ``max_states`` bounds every sequential process, ``max_expansion`` every range, label and set.
    Raises :class:`~assured.planning.fsp.nodes.FspError` (an ``InputError``) for text outside
    the supported subset.
    """
    return FspModel(parse_program(text, source), max_states=max_states,
                    max_expansion=max_expansion, progress=progress)


def load_fsp(path: str | Path, *, progress: Callable[[str, int], None] | None = None,
             **limits: int) -> FspModel:
    """Read an FSP file (``.lts`` or ``.fsp``); see :func:`parse_fsp`."""
    file = Path(path)
    return parse_fsp(read_text(file, "FSP file"), str(file), progress=progress, **limits)
