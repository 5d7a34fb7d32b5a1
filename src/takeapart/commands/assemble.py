"""``takeapart assemble SKILL``: assemble with the reversed learned disassembly, ILC and exceptions."""

from __future__ import annotations

import argparse
from typing import Any

from takeapart.commands import (
    MAX_ILC_CYCLES,
    MAX_JOBS,
    MAX_SEED,
    MAX_TRIALS,
    default_jobs,
    path_text,
    require_at_least,
    require_at_most,
)


def add_parser(subparsers: Any) -> None:
    """Register ``assemble``."""
    p = subparsers.add_parser(
        "assemble",
        help="assemble with a learned skill: reversal, force monitoring, ILC (paper Sec. IV, Fig. 6)",
        description=(
            "Each trial replays the learned disassembly from the assembled state, then assembles with the "
            "reversed policy under force monitoring (slow down, back off, retry). First, --ilc-cycles "
            "cycles of ILC run on the deterministic scene (--offset); the trials then use the learned "
            "correction, with the random errors of --perturb. Writes DIR/summary.json, DIR/forces.png, "
            "DIR/exceptions.png and DIR/skill.json (the skill with its ILC correction)."
        ),
    )
    p.add_argument(
        "skill",
        type=path_text,
        metavar="SKILL",
        help="a skill file, or the --out folder of 'takeapart learn'",
    )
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
        help="per-trial random errors: grasp=M casing=M casing_deg=DEG friction=LO:HI sensor=N push=N",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="parallel processes for the trials (default: the CPU cores); the results do not depend on it",
    )
    p.add_argument(
        "--task", type=path_text, default=None, help="refuse the skill unless it was learned on this task"
    )
    p.add_argument(
        "--config",
        type=path_text,
        default=None,
        metavar="TASK",
        help="a task file (or bundled name) whose [assembly] and [ilc] keys change the force monitoring "
        "and the ILC from the skill's settings (those its task file gave, over the defaults; a stored "
        "ILC correction: its own), and whose [task] force_limit, torque_limit replace the skill's; the "
        "scene and the compliance stay the skill's",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the random perturbations (default 0)")
    p.add_argument(
        "--film",
        action="store_true",
        help="also film trial 0's assembly offscreen into assembly.gif (its trial is unchanged)",
    )
    p.add_argument(
        "--out", type=path_text, default="runs/assemble", help="results folder (default runs/assemble)"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the assembly experiment and print a short table."""
    from takeapart.experiments.assembly_ilc import (
        parse_offset,
        parse_perturbations,
        run_assembly_from_skill,
    )

    require_at_least(0, {"--trials": args.trials, "--ilc-cycles": args.ilc_cycles, "--seed": args.seed})
    require_at_least(1, {"--jobs": args.jobs})
    require_at_most(
        {
            "--trials": (args.trials, MAX_TRIALS),
            "--ilc-cycles": (args.ilc_cycles, MAX_ILC_CYCLES),
            "--jobs": (args.jobs, MAX_JOBS),
            "--seed": (args.seed, MAX_SEED),
        }
    )
    offset = parse_offset(args.offset)
    perturbations = parse_perturbations(args.perturb)
    _check_displacement(args, offset, perturbations)
    config = None
    if args.config is not None:
        from takeapart.tasks import load_task

        config = load_task(args.config)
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
        jobs=default_jobs(args.trials) if args.jobs is None else args.jobs,
        config=config,
        film=args.film,
    )
    print(result.table())
    if args.film and "film" not in result.summary:
        why = "--trials 0" if args.trials == 0 else "its replay could not place the part"
        print(f"note: --film: trial 0 made no assembly to film ({why})")
    if config is not None:  # what a task file holds beyond the assembly's settings changes nothing here
        unused = [f"[{name}]" for name in ("scene", "learning", "explorer") if name in config.raw]
        if "search" in config.raw.get("task", {}):
            unused.append("[task] search")
        if unused:
            print(
                f"note: {', '.join(unused)} of {config.source} {'is' if len(unused) == 1 else 'are'} not "
                "used by assemble: the scene, the "
                "search and what was learned are the skill's"
            )
    return 0


def _check_displacement(args: argparse.Namespace, offset: tuple[float, ...], perturbations: Any) -> None:
    """Refuse an --offset and a random casing displacement that together leave what the scenes take."""
    from takeapart.errors import InputError

    most_m = max(abs(v) for v in offset[:2]) + perturbations.casing
    most_deg = abs(offset[3]) + perturbations.casing_deg
    if most_m > perturbations.MAX_M or most_deg > perturbations.MAX_DEG:
        raise InputError(
            f"--offset {args.offset!r} with --perturb casing={perturbations.casing:g} "
            f"casing_deg={perturbations.casing_deg:g}: the casing would be up to {most_m * 1e3:g} mm and "
            f"{most_deg:g}° off; expected within {perturbations.MAX_M * 1e3:g} mm and "
            f"{perturbations.MAX_DEG:g}° together"
        )
