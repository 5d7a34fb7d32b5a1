"""The robot seam holds without MuJoCo: learning on the point mass, and the example's own robot (learning,
saving and assembling through the seam), import no MuJoCo. A real arm in the simulator's place needs
none; the scenes' parameters a task file holds are read without it (``worlds/sim/params.py``)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "your_own_robot.py"


def test_the_point_mass_and_a_robot_of_ones_own_import_no_mujoco(tmp_path: Path) -> None:
    code = textwrap.dedent(
        f"""
        import runpy, sys
        from takeapart.cli import main
        out, own = {str(tmp_path / "learn")!r}, {str(tmp_path / "own")!r}
        learn = ["learn", "bulb", "--world", "pointmass", "--episodes", "1", "--jobs", "1"]
        assert main([*learn, "--out", out]) == 0
        assert "mujoco" not in sys.modules, "learn --world pointmass"
        sys.argv = [{str(EXAMPLE)!r}, "--episodes", "2", "--ilc-cycles", "0", "--out", own]
        try:
            runpy.run_path(sys.argv[0], run_name="__main__")
        except SystemExit as exc:
            assert not exc.code, exc.code
        print("mujoco modules:", sorted(m for m in sys.modules if m.split(".")[0] == "mujoco"))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=900, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip().splitlines()[-1] == "mujoco modules: []"
    assert (tmp_path / "learn" / "skill.json").is_file()
    assert (tmp_path / "own" / "skill.json").is_file()
