"""Re-record the golden logs: ``python -m tests.data.golden.make`` (from the repository root).

Each golden is a small generated building and the log of ``cuppe mission`` on it, with the options
below. The logs carry their maps and options, so the test needs nothing else. Re-record only when a
change of the mission is intended, and say in the commit what changed and why.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from planners.buildings import generate_building
from planners.maps import write_pgm

HERE = Path(__file__).parent
GOLDENS = {
    # name: (width px, height px, cups, seed, cuppe mission flags)
    "sweep-tray3": (400, 200, 9, 11, ["--tray", "3"]),
    "cups-unload30": (400, 200, 10, 5, ["--task", "cups", "--tray", "2", "--unload-s", "30", "--speed-kmh", "4"]),
}


def main() -> int:
    cuppe = str(Path(sys.executable).with_name("cuppe"))
    for name, (w, h, cups, seed, flags) in GOLDENS.items():
        with tempfile.TemporaryDirectory() as tmp:
            pgm = Path(tmp) / f"{name}.pgm"  # the log carries it as an attachment
            write_pgm(pgm, generate_building(w, h, cups=cups, seed=seed))
            proc = subprocess.run(
                [cuppe, "mission", "--map", str(pgm), "--out", str(Path(tmp) / "runs"), "-q", *flags],
                capture_output=True,
                text=True,
                timeout=300,
            )
            if proc.returncode != 0:
                print(proc.stderr, file=sys.stderr)
                return 1
            log = Path(proc.stdout.strip().splitlines()[-1])
            shutil.copyfile(log, HERE / f"{name}.mcap")
        print(f"{name}: {(HERE / f'{name}.mcap').stat().st_size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
