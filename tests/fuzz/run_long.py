"""The fuzz set at a larger budget: ``python tests/fuzz/run_long.py [SCALE]`` (default 40).

The normal run (``make test``) gives every property its budget of examples, about a minute in
all; this runs the same properties with SCALE times as many, for the issue's target of
100,000 inputs and more, and prints how many each parser got. Options after SCALE go to pytest.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

if __name__ == "__main__":
    scale = sys.argv[1] if len(sys.argv) > 1 else "40"
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "HEPHAESTOS_FUZZ_SCALE": scale}
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(root / "tests" / "fuzz"),
               *sys.argv[2:]]
    sys.exit(subprocess.run(command, cwd=root, env=env).returncode)
