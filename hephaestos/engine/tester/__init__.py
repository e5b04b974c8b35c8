"""The rule tester (``hephaestos test``): tests as data next to the rule bases, as ``opa test`` has them.

Layers that do not reach back: ``spec`` (pydantic models of a test file, its JSON
Schema), ``loader`` (YAML with positions -> cases, errors as located
Diagnostics), ``inputs`` (a case's drawing, scene and item tables), ``runner``
(run the cases on the tested rule base, check the expectations, explain the
failures), ``coverage`` (which rules fired; which branches of their conditions
some case depends on), ``junit`` (JUnit XML for CI). The format is in
``docs/rule-tests.md``; the bundled rule bases' tests are in
``hephaestos/rules/tests/``.
"""

from hephaestos.engine.tester.coverage import Coverage, coverage
from hephaestos.engine.tester.junit import junit_xml, write_junit
from hephaestos.engine.tester.loader import TEST_CODES, TEST_SUFFIX, find_test_files, read_test_file
from hephaestos.engine.tester.runner import CaseResult, Failure, RuleTestReport, run_paths

__all__ = [
    "TEST_CODES",
    "TEST_SUFFIX",
    "find_test_files",
    "read_test_file",
    "run_paths",
    "RuleTestReport",
    "CaseResult",
    "Failure",
    "coverage",
    "Coverage",
    "junit_xml",
    "write_junit",
]
