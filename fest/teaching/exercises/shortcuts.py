"""Implement-it exercises ask for the student's own function: a call of fest's does not score.

Each implement-it check names the library functions, methods and classes that would answer it
(its *references*, :data:`REFERENCES`, e.g. ``dp.policy_evaluation``). Before the
check runs a student's function, :func:`shortcut_in` reads the function's code, its globals,
defaults and closures (and, the same way, every function of the student's own that it calls)
for a reference or a module that holds one; while the function runs, :func:`guarded` makes
every reference raise, so a call that goes through other library code is caught as well.
Either way the verdict is a kind "not yet": the exercise asks for the student's own version.
"""

from __future__ import annotations

import dis
import inspect
import sys
import sysconfig
import types
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from fest.domains import base
from fest.learning import agents, hexq, iti, policies, qlearning
from fest.models import dp, factored, mdp, sdp
from fest.report.claims import explanations
from fest.report.claims.rules import optimal
from fest.structures import diff_graph, est, factored_est, history, initial_tree

__all__ = ["REFERENCES", "ShortcutUsed", "guarded", "refusal", "shortcut_in"]


#: The library's answers to each implement-it exercise, by the exercise's name in its verdict:
#: a student's function that uses one does not score.
REFERENCES: dict[str, tuple[Any, ...]] = {
    "policy value": (dp.policy_evaluation, dp.iterative_policy_evaluation, dp.policy_iteration),
    "taxi valid states": (
        base.FactoredEnv.valid_states,
        factored.FactoredMDP.valid_states,
        factored.FactoredMDP.is_valid,
    ),
    "Bellman backup": (mdp.MDP.q_values, dp.value_iteration),
    "greedy policy": (dp.greedy_policy, mdp.MDP.q_values),
    "iterative policy evaluation": (
        dp.iterative_policy_evaluation,
        dp.policy_evaluation,
        dp.policy_iteration,
    ),
    "Q-learning loop": (qlearning.QLearning,),
    "probable histories": (history.probable_histories, history.probable_paths),
    "ADD-HISTORY": (est.ExtendedSequenceTree,),
    "history diff": (history.history_diff, history.state_diff),
    "replay": (history.apply_diff,),
    "tree edges": (initial_tree.InitialStateTree,),
    "F-EST size": (factored_est.FactoredEST,),
    "ADD-STATE-DIFF": (diff_graph.DifferenceGraph,),
    "containment test": (diff_graph.DifferenceGraph,),
    "FACTORED-EST-ADD-HISTORY": (
        factored_est.FactoredEST,
        diff_graph.DifferenceGraph,
        initial_tree.InitialStateTree,
    ),
    "conflation share": (factored_est.conflation_share,),
    "decays until pruned": (initial_tree.InitialStateTree, explanations.decays_to_prune),
    "factored epsilon-greedy": (
        policies.factored_epsilon_greedy,
        policies.choose,
        policies.epsilon_greedy,
    ),
    "Alg. 13 loop": (agents.SequenceLearner,),
    "variable order": (hexq.variable_order, hexq.change_counts),
    "first optimal episode": (optimal.first_near_optimal,),
    "EST units": (est.ExtendedSequenceTree,),
    "DBN parents": (factored.ActionDBN.parents,),
    "Merge with max": (sdp.merge,),
    "one Regress": (sdp.regress,),
    "chi-square": (iti.chi_square,),
    "best split": (iti.ITITree, iti.ModelLearner),
    "many lamps": (),  # fest has no such domain; its hidden model is refused like any check's
    "locked in": (optimal.locked_in,),
}


class ShortcutUsed(Exception):
    """Raised by a guarded reference when a student's function calls it."""

    def __init__(self, label: str) -> None:
        super().__init__(label)
        self.label = label


def _place(obj: Any) -> tuple[Any, str]:
    """``(owner, attribute)`` where a reference lives: its module, or its class (a method)."""
    module = sys.modules[obj.__module__]
    *path, attr = obj.__qualname__.split(".")
    owner = module
    for name in path:
        owner = getattr(owner, name)
    return owner, attr


def _label(obj: Any) -> str:
    """How a student sees a reference: ``dp.policy_evaluation``, ``MDP.q_values``,
    ``FactoredEST``."""
    if inspect.isclass(obj) or "." in obj.__qualname__:
        return obj.__qualname__
    return f"{obj.__module__.rpartition('.')[2]}.{obj.__name__}"


def _codes(code: types.CodeType) -> Iterator[types.CodeType]:
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _codes(const)


#: Where fest and the installed libraries live: code from there is not the student's.
_LIBRARY = (str(Path(__file__).resolve().parents[2]),
            *(sysconfig.get_paths()[key] for key in ("stdlib", "platstdlib", "purelib",
                                                     "platlib")))


def _in_fest(f: types.FunctionType) -> bool:
    return Path(f.__code__.co_filename).resolve().is_relative_to(_LIBRARY[0])


def _wrapper(f: types.FunctionType) -> bool:
    """True for a check's own wrapper around the student's function (a local function of a
    check)."""
    return f.__module__.startswith(__package__) and "<locals>" in f.__qualname__


def _students(obj: Any) -> bool:
    """True for a Python function written outside fest and the installed libraries (a
    student's, defined in a notebook cell, a doctest or a test)."""
    return isinstance(obj, types.FunctionType) and \
        not str(Path(obj.__code__.co_filename).resolve()).startswith(_LIBRARY)


def _held(f: Any) -> list[Any]:
    """What a function holds: the globals its code names, its closure, its defaults."""
    code = getattr(f, "__code__", None)
    if code is None:
        return []
    used = set()
    for c in _codes(code):
        used |= set(c.co_names)
    held = [f.__globals__[n] for n in used if n in f.__globals__]
    held += [cell.cell_contents for cell in (f.__closure__ or ()) if _filled(cell)]
    return held + list(f.__defaults__ or ()) + list((f.__kwdefaults__ or {}).values())


def _attributes(code: types.CodeType) -> set[str]:
    """The names ``code`` reads as attributes (``x.name``), not as globals or locals."""
    return {ins.argval for ins in dis.get_instructions(code)
            if ins.opname in ("LOAD_ATTR", "LOAD_METHOD")}


def _reached(fn: Callable[..., Any]) -> tuple[set[str], list[Any]]:
    """The attribute names the student's code reads and the objects it can reach.

    The student's code is ``fn`` if it is the student's, else the student's functions that
    ``fn`` (a check's wrapper) holds; then every function of the student's that it holds, and
    so on. Modules reach their submodules by the attributes read (``fest.models.dp``)."""
    fn = inspect.unwrap(fn)
    todo = [fn] if _students(fn) else [v for v in _held(fn) if _students(v)]
    names: set[str] = set()
    values: list[Any] = []
    seen: set[int] = set()
    while todo:
        f = inspect.unwrap(todo.pop())
        if id(f) in seen:
            continue
        seen.add(id(f))
        for c in _codes(f.__code__):
            names |= _attributes(c)
        held = _held(f)
        values += held
        todo += [v for v in held if _students(v)]
    modules = [v for v in values if isinstance(v, types.ModuleType)]
    while modules:
        module = modules.pop()
        for name in names:
            sub = module.__dict__.get(name)
            if isinstance(sub, types.ModuleType) and all(sub is not v for v in values):
                values.append(sub)
                modules.append(sub)
    return names, values


def _itself(fn: Any) -> list[Any]:
    """``fn`` and what it wraps (a partial's function, a bound method's function): a
    reference handed over as it is (``check(iti.chi_square)``) is a shortcut too."""
    out = []
    while fn is not None and all(fn is not f for f in out):
        out.append(fn)
        fn = getattr(fn, "func", None) or getattr(fn, "__func__", None) or \
            getattr(fn, "__wrapped__", None)
    return out


def _filled(cell: types.CellType) -> bool:
    try:
        cell.cell_contents  # noqa: B018
    except ValueError:  # an empty cell (a name assigned later)
        return False
    return True


def shortcut_in(fn: Callable[..., Any], references: Sequence[Any]) -> str | None:
    """The first reference ``fn`` reaches, as a student would name it; None if it reaches none.

    A reference is reached when the student's code (``fn``, or the student's functions that
    ``fn`` holds or calls) holds it, holds the module or class it lives in and reads it from
    there (``dp.policy_evaluation``, ``sdp.merge``), or reads a method reference as an
    attribute of any object (``mdp.q_values(V)``).

    Examples
    --------
    >>> from fest.models import dp, mdp
    >>> shortcut_in(lambda m, pi: dp.policy_evaluation(m, pi), [dp.policy_evaluation])
    'dp.policy_evaluation'
    >>> shortcut_in(lambda m, V: m.q_values(V).argmax(0), [mdp.MDP.q_values])
    'MDP.q_values'
    >>> shortcut_in(dp.policy_evaluation, [dp.policy_evaluation])
    'dp.policy_evaluation'
    >>> shortcut_in(lambda m, pi: sum(pi), [dp.policy_evaluation]) is None
    True
    """
    handed = _itself(fn)
    for f in handed:  # fest's own function handed over as the answer (a private one too)
        if isinstance(f, types.FunctionType) and _in_fest(f) and not _wrapper(f):
            return _label(f)
    names, values = _reached(fn)
    read = [getattr(v, n) for v in values if isinstance(v, types.ModuleType)
            for n in names if n in vars(v)]
    for value in values + read:  # a check's own hidden reference, from its module
        if isinstance(value, types.FunctionType) and value.__module__.startswith(__package__) \
                and not _wrapper(value):
            return _label(value)
    values += handed
    for obj in references:
        owner, attr = _place(obj)
        for value in values:
            if value is obj or (isinstance(value, types.ModuleType) and attr in names
                                and getattr(value, attr, None) is obj):
                return _label(obj)
        if inspect.isclass(owner) and attr in names:  # a method, named on any object
            return _label(obj)
    return None


def refusal(label: str) -> tuple[str, str]:
    """(message, hint) of the not-yet verdict for a function that used ``label``."""
    return (f"your function uses fest's {label}: this exercise asks you to write it yourself",
            f"write it without {label}; plain Python and numpy are fine")


@contextmanager
def guarded(references: Sequence[Any]) -> Iterator[list[str]]:
    """While the block runs, every reference raises :class:`ShortcutUsed` when called (a class
    when it is made): a student's function that reaches it through other code is caught.

    The block gets a list that holds the label of every reference called, so a refusal that
    the student's code catches and swallows still counts."""
    saved: list[tuple[Any, str, Any]] = []
    used: list[str] = []
    try:
        for obj in references:
            owner, attr = _place(obj)
            refused = _raiser(_label(obj), used)
            if inspect.isclass(obj):
                saved.append((obj, "__init__", obj.__dict__.get("__init__")))
                obj.__init__ = refused
            elif inspect.isclass(owner):  # a method
                saved.append((owner, attr, owner.__dict__.get(attr)))
                setattr(owner, attr, refused)
            else:  # a function: in every module of fest that binds it (re-exports too)
                for module in [m for n, m in list(sys.modules.items())
                               if n.split(".")[0] == "fest" and m is not None]:
                    for key, value in list(vars(module).items()):
                        if value is obj:
                            saved.append((module, key, obj))
                            setattr(module, key, refused)
        yield used
    finally:
        for owner, attr, original in reversed(saved):
            if original is None:
                delattr(owner, attr)
            else:
                setattr(owner, attr, original)


def _raiser(label: str, used: list[str]) -> Callable[..., Any]:
    def refused(*args: Any, **kwargs: Any) -> Any:
        used.append(label)
        raise ShortcutUsed(label)
    return refused
