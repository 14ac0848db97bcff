"""The environments' observation, reward and info documentation, generated from the declarations.

The Observation Space, Rewards and Info sections of SoftJet-v0's and SoftJet3D-v0's docstrings
are written here from the vehicle's tables (:mod:`~softjet_env.envs.vehicles`) and the registered
tasks' declarations (``observation_entries``, ``reward_doc``, ``reward_terms``, ``info_entries``,
:mod:`~softjet_env.envs.tasks`), so the docs cannot drift from the code (tests/test_env_docs.py).
The tasks' rows of the Arguments table come from their options' declarations (``TaskOption``).
An adapter's docstring holds the markers ``@@OBSERVATIONS@@``, ``@@REWARDS@@``, ``@@INFO@@`` and
``@@TASK_OPTIONS@@``; :func:`document` replaces them.
"""

from __future__ import annotations

import textwrap

from .vehicles import MOTOR_INFO, Vehicle

MARKERS = ("@@OBSERVATIONS@@", "@@REWARDS@@", "@@INFO@@", "@@TASK_OPTIONS@@")


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def observation_table(vehicle: type[Vehicle], tasks: dict) -> list[str]:
    """The observation table: the vehicle's entries, then each task's from the same index."""
    rows = [(str(i), e.description, e.scale, e.unit) for i, e in enumerate(vehicle.observation_entries)]
    k = len(vehicle.observation_entries)
    for name, cls in tasks.items():
        for j, e in enumerate(cls.observation_entries):
            rows.append((str(k + j), f"``{name}``: {e.description}", e.scale, e.unit))
    counts = ", ".join(f"``{name}``: {len(cls.observation_entries)}" for name, cls in tasks.items())
    lead = (f"``Box(-inf, inf, ({k} + k,), float32)``: the vehicle's {k} entries, then the task's k "
            f"({counts}). Always finite.")
    return [*textwrap.wrap(lead, 96), "", *_table(("Num", "Observation", "Scaling", "Unit"), rows)]


def reward_lines(tasks: dict) -> list[str]:
    """Each task's reward (its ``reward_doc``) and its reward terms."""
    out = []
    for name, cls in tasks.items():
        terms = ", ".join(f"``{t}``" for t in cls.reward_terms)
        text = f"* ``{name}``: {' '.join(cls.reward_doc.split())} Reward terms (they sum to the reward): {terms}."
        out += textwrap.wrap(text, 96, subsequent_indent="  ")
    out += ["", "The reward terms are in the info after a step. An unstable step scores 0."]
    return out


def info_table(vehicle: type[Vehicle], tasks: dict) -> list[str]:
    """The info keys: the vehicle's and the core's, the motor reading's, each task's."""
    rows = [(f"``{e.name}``", e.unit, e.description) for e in vehicle.info_entries]
    rows += [(f"``{e.name}``", e.unit, f"``loaded_speed=\"motor\"`` only: {e.description}") for e in MOTOR_INFO]
    for name, cls in tasks.items():
        rows += [(f"``{e.name}``", e.unit, f"``{name}``: {e.description}") for e in cls.info_entries]
    return [*_table(("Key", "Unit", "Meaning"), rows), "",
            "After a step the info also holds the step's reward terms (Rewards). Energy keys are 0 after a reset."]


def option_rows(tasks: dict) -> list[str]:
    """The Arguments table's rows of the tasks' options (each once, with the tasks that read it)."""
    seen: dict[str, tuple] = {}
    for name, cls in tasks.items():
        for o in cls.options:
            seen.setdefault(o.name, (o, []))[1].append(name)
    rows = []
    for o, users in seen.values():
        who = " and ".join(f"``{u}``" for u in users)
        default = repr(o.default) if not isinstance(o.default, float) else f"{o.default:.6g}"
        rows.append(f"| ``{o.name}`` | {o.type} | ``{default}`` | {who} only (another task refuses a value other "
                    f"than the default): {o.doc} |")
    return rows


def document(cls, vehicle: type[Vehicle], tasks: dict) -> None:
    """Fill the markers of ``cls.__doc__`` with the tables of ``vehicle`` and ``tasks``."""
    doc = cls.__doc__
    if doc is None or not all(m in doc for m in MARKERS):
        return  # docstrings stripped (python -OO), or already documented
    blocks = (observation_table(vehicle, tasks), reward_lines(tasks), info_table(vehicle, tasks), option_rows(tasks))
    for marker, lines in zip(MARKERS, blocks, strict=True):
        line = next(x for x in doc.splitlines() if marker in x)
        indent = line[: len(line) - len(line.lstrip())]
        doc = doc.replace(line, "\n".join(indent + x if x else "" for x in lines))
    cls.__doc__ = doc


__all__ = ["MARKERS", "document", "info_table", "observation_table", "option_rows", "reward_lines"]
