"""The fuzz set's budget, and a count of the inputs each parser was given.

Every property runs ``budget(n)`` examples: ``n`` in the normal run (the whole set takes
about a minute), ``n`` times ``$HEPHAESTOS_FUZZ_SCALE`` in a longer one
(``tests/fuzz/run_long.py``). The deadline of an example is what "no hang" means here: an
input that keeps taking longer than it fails the test. At the end of a run the number of
inputs per parser is printed.
"""

from __future__ import annotations

import collections
import os
import tempfile

from hypothesis import HealthCheck, settings
from hypothesis.configuration import set_hypothesis_home_dir

#: Inputs given to each parser in this run.
COUNTS: collections.Counter = collections.Counter()

SCALE = float(os.environ.get("HEPHAESTOS_FUZZ_SCALE", "1"))

# No example database, and hypothesis's caches in a temporary folder: the fuzz set writes nothing
# into the checkout (.hypothesis/).
set_hypothesis_home_dir(tempfile.mkdtemp(prefix="hephaestos-hypothesis-"))
settings.register_profile(
    "hephaestos-fuzz",
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)
settings.load_profile("hephaestos-fuzz")


def budget(examples: int, deadline_ms: int) -> settings:
    """Settings of a property: ``examples`` inputs (scaled), each within ``deadline_ms``."""
    return settings(max_examples=max(1, int(examples * SCALE)), deadline=deadline_ms)


def pytest_terminal_summary(terminalreporter) -> None:
    if COUNTS:
        terminalreporter.write_line(
            "fuzz inputs: " + ", ".join(f"{name} {n}" for name, n in sorted(COUNTS.items()))
            + f" (total {sum(COUNTS.values())})"
        )
