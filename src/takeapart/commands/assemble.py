"""``takeapart assemble SKILL``: assemble with the reversed learned disassembly, ILC and exceptions."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(subparsers: Any) -> None:
    """Register ``assemble``."""
    p = subparsers.add_parser(
        "assemble",
        help="assemble with a learned skill: reversal, force monitoring, ILC (paper Sec. IV, Fig. 6)",
        description=(
            "Each trial replays the learned disassembly from the assembled state, then assembles with the "
            "reversed policy under force monitoring (slow down, back off, retry). First, --ilc-cycles "
            "cycles of ILC run on the deterministic scene (--offset); the trials then use the learned "
            "correction, with the random errors of --perturb. Writes DIR/summary.json, DIR/forces.png "
            "and DIR/skill.json (the skill with its ILC correction)."
        ),
    )
    p.add_argument("skill", metavar="SKILL", help="a skill file, or the --out folder of 'takeapart learn'")
    p.add_argument("--trials", type=int, default=20, help="assembly trials after ILC (default 20)")
    p.add_argument("--ilc-cycles", type=int, default=5, help="ILC cycles before the trials (default 5)")
    p.add_argument(
        "--offset",
        default="0,0,0,0",
        metavar="DX,DY,DZ,RZ_DEG",
        help="displace the fixed part deterministically (m, m, m, deg): an error ILC can learn",
    )
    p.add_argument(
        "--perturb",
        nargs="*",
        default=[],
        metavar="NAME=VALUE",
        help="per-trial random errors: grasp=M casing=M casing_deg=DEG friction=LO:HI sensor=N",
    )
    p.add_argument("--task", default=None, help="refuse the skill unless it was learned on this task")
    p.add_argument("--seed", type=int, default=0, help="seed of the random perturbations (default 0)")
    p.add_argument("--out", default="runs/assemble", help="results folder (default runs/assemble)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the assembly experiment and print a short table."""
    from takeapart.errors import InputError
    from takeapart.experiments.assembly_ilc import (
        parse_offset,
        parse_perturbations,
        run_assembly_from_skill,
    )

    if args.trials < 0 or args.ilc_cycles < 0:
        raise InputError("--trials and --ilc-cycles: expected non-negative integers")
    offset = parse_offset(args.offset)
    perturbations = parse_perturbations(args.perturb)
    result = run_assembly_from_skill(
        args.skill,
        out=args.out,
        trials=args.trials,
        ilc_cycles=args.ilc_cycles,
        offset=offset,
        perturbations=perturbations,
        seed=args.seed,
        task=args.task,
        progress=True,
    )
    print(result.table())
    return 0
