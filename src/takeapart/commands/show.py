"""``takeapart show SKILL``: what a learned skill holds, as a table (or JSON with ``--json``)."""

from __future__ import annotations

import argparse
from typing import Any

from takeapart.commands import counted, path_text


def add_parser(subparsers: Any) -> None:
    """Register ``show``."""
    p = subparsers.add_parser(
        "show",
        help="print a learned skill: its states, actions, Q values, edges and greedy disassembly",
        description=(
            "Prints the key states of a skill (kind and place in the searched DOFs), every action with "
            "where it leads, its Q value and the recorded edge's duration and peak wrench, then the "
            "greedy disassembly that 'assemble' runs backwards, and a note if 'assemble' would refuse the "
            "skill's scene parameters. Reads nothing but the skill file (and a layout file it names)."
        ),
    )
    p.add_argument(
        "skill", type=path_text, metavar="SKILL", help="a skill file, or the --out folder of 'learn'"
    )
    p.add_argument("--json", action="store_true", help="print the same as one JSON object instead")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Load the skill (refusing a bad one with one line) and print it."""
    import json

    from takeapart.skill import load_skill, scene_params_problem, skill_overview, skill_path

    skill = load_skill(args.skill)
    overview = skill_overview(skill)
    problem = scene_params_problem(skill, str(skill_path(args.skill)))
    if args.json:
        print(json.dumps({**overview, "scene_params_problem": problem}, sort_keys=True))
    else:
        print("\n".join(overview_lines(overview)))
        if problem is not None:
            print(f"note: 'takeapart assemble' would refuse its scene: {problem}")
    return 0


def overview_lines(o: dict[str, Any]) -> list[str]:
    """The table of :func:`~takeapart.skill.skill_overview`'s data, one string a line."""
    kinds: dict[str, int] = {}
    for state in o["states"]:
        kinds[state["kind"]] = kinds.get(state["kind"], 0) + 1
    learning = ", ".join(f"{k} {v}" for k, v in o["learning"].items())
    ilc = "none"
    if o["ilc"] is not None:
        c = o["ilc"]["config"]
        ilc = (
            f"{o['ilc_cycles']} cycles, largest {o['ilc']['largest_offset_mm']:.2f} mm and "
            f"{o['ilc']['largest_rotation_deg']:.2f}° (gain {c['gain']:g}, saturation "
            f"{c['max_offset'] * 1e3:g} mm and {c['max_rotation_deg']:g}°)"
        )
    counts = ", ".join(f"{k} {n}" for k, n in kinds.items())
    header = f"{'state':>5}  {'kind':9} {'place':24} {'action':>8}  {'to':>3} {'Q':>8}  {'edge s':>6}  peak N"
    lines = [
        f"skill of task {o['task']} (scene {o['scene']}), searched {' '.join(o['search'])}; {learning}",
        f"{counted(len(o['states']), 'state')} ({counts}); ILC correction: {ilc}",
        "",
        header,
    ]
    for state in o["states"]:
        place = ", ".join(
            f"{k.rsplit('_', 1)[0]} {_number(v)} {k.rsplit('_', 1)[1]}" for k, v in state["place"].items()
        )
        head = f"{state['id']:>5}  {state['kind']:9} {place:24}"
        if not state["actions"]:
            lines.append(head.rstrip())
        for i, a in enumerate(state["actions"]):
            name = "back" if a["direction"] is None else a["direction"]
            to = "-" if a["to"] is None else str(a["to"])
            duration = "" if a["duration_s"] is None else f"{a['duration_s']:.1f}"
            peak = "" if a["peak_force_N"] is None else f"{a['peak_force_N']:.1f}"
            note = (
                " (dropped)" if a["dropped"] else ("" if a["explored"] or name == "back" else " (unexplored)")
            )
            lead = head if i == 0 else " " * len(head)
            row = f"{lead} {name:>8}  {to:>3} {a['q']:>8.3f}  {duration:>6}  {peak:>6}{note}"
            lines.append(row.rstrip())
    lines.append("")
    if o["greedy_path"]:
        steps = [str(o["greedy_path"][0][0])]
        for s, a in o["greedy_path"]:
            action = o["states"][s]["actions"][a]
            steps.append(f"-{action['direction'] or 'back'}-> {action['to']}")
        lines.append(
            f"greedy disassembly: {' '.join(steps)} ({len(o['greedy_path'])} steps, "
            f"{o['greedy_duration_s']:.1f} s)"
        )
    else:
        lines.append("greedy disassembly: none (the greedy policy does not reach the target)")
    run = o.get("run")
    if run is not None:
        actions = " ".join(str(n) for n in run["actions"])
        them = "it" if run["roll_outs"] == 1 else "them"
        lines.append(
            f"learned in {counted(run['roll_outs'], 'roll-out')} ({actions} actions; "
            f"{run['sim_time_s']:.1f} s of robot time); 'takeapart learn TASK --resume SKILL' goes on "
            f"with {them}"
        )
    for table in ("assembly", "ilc"):
        given = o[f"{table}_config"]
        if given:
            keys = ", ".join(f"{k} = {v!r}" for k, v in sorted(given.items()))
            lines.append(f"[{table}] of its task file, for 'assemble': {keys}")
    return lines


def _number(value: float) -> str:
    """One decimal, without the sign of a value that rounds to zero (no "-0.0")."""
    return f"{value:.1f}" if round(value, 1) != 0 else "0.0"
