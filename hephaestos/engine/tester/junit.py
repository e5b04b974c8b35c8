"""JUnit XML of a rule test run, for CI: one testsuite per test file, one testcase per case.

The format is the one pytest's ``--junitxml`` writes and CI servers read:
``<testsuites><testsuite name tests failures errors time><testcase classname name
file line time><failure message>...``. A test file that does not load is one
testcase with an ``<error>`` holding its diagnostics.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["junit_xml", "write_junit"]


def junit_xml(report) -> str:
    """The JUnit XML text of ``report`` (a ``RuleTestReport``)."""
    root = ET.Element("testsuites", name="hephaestos test", tests=str(len(report.cases)),
                      failures=str(report.failed), errors=str(len(report.errors)), time=f"{report.seconds:.3f}")
    suites: dict[str, ET.Element] = {}
    for c in report.cases:
        file = c.case.file
        if file not in suites:
            suites[file] = ET.SubElement(root, "testsuite", name=Path(file).name, file=file)
        case = ET.SubElement(suites[file], "testcase", classname=Path(file).name.removesuffix(".test.yaml"),
                             name=c.case.spec.name, file=file, line=str(c.case.loc.line), time=f"{c.seconds:.4f}")
        if c.failures:
            failure = ET.SubElement(case, "failure", message=c.failures[0].message)
            failure.text = "\n".join(f.format() for f in c.failures)
    by_file: dict[str, list] = {}
    for d in report.errors:
        by_file.setdefault(d.file, []).append(d)
    for file, diags in by_file.items():
        suite = ET.SubElement(root, "testsuite", name=Path(file).name, file=file)
        case = ET.SubElement(suite, "testcase", classname=Path(file).name, name="load", file=file, line=str(diags[0].line))
        error = ET.SubElement(case, "error", message=str(diags[0]))
        error.text = "\n".join(d.format() for d in diags)
    for suite in root.iter("testsuite"):
        cases = list(suite.iter("testcase"))
        suite.set("tests", str(len(cases)))
        suite.set("failures", str(sum(1 for t in cases if t.find("failure") is not None)))
        suite.set("errors", str(sum(1 for t in cases if t.find("error") is not None)))
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_junit(report, path: str | Path) -> Path:
    """Write the JUnit XML of ``report`` to ``path``, whole or not at all."""
    from hephaestos.atomic import write_atomic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, junit_xml(report))
    return path
