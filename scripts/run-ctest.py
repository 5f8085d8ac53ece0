#!/usr/bin/env python3
"""Runs ctest in a build directory and counts its verdicts from ctest's JUnit report.

A test passes only if it ran and passed. Failed, skipped (SKIP_RETURN_CODE, GTEST_SKIP), not run
(missing executable) and disabled tests count as failed, and so does a run without any test. The
last line is "ctest: P passed, F failed"; the exit status is 0 only when F is 0 and P is not.

Usage: scripts/run-ctest.py BUILD_DIR [CTEST_ARGS...]
       scripts/run-ctest.py --self-test   runs ctest on tiny projects whose verdicts are known
"""
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET


def verdicts(junit_path):
    """[(test name, "passed" | why it did not pass)] from a ctest JUnit file."""
    if not os.path.exists(junit_path):
        return []
    out = []
    for case in ET.parse(junit_path).getroot().iter("testcase"):
        status = case.get("status")
        if status == "run" and case.find("failure") is None:
            out.append((case.get("name"), "passed"))
        elif status == "fail":
            out.append((case.get("name"), "failed"))
        elif case.find("skipped") is not None:
            out.append((case.get("name"), "not run: " + (case.find("skipped").get("message") or "skipped")))
        else:
            out.append((case.get("name"), status or "unknown"))
    return out


def run(build_dir, ctest_args=()):
    with tempfile.TemporaryDirectory() as tmp:
        junit = os.path.join(tmp, "ctest.xml")
        rc = subprocess.run(["ctest", "--test-dir", build_dir, "--no-tests=error", "--output-junit", junit,
                             *ctest_args]).returncode
        results = verdicts(junit)
    passed = sum(1 for _, v in results if v == "passed")
    failed = len(results) - passed
    for name, v in results:
        if v != "passed":
            print(f"ctest: {name}: {v}")
    if not results:
        print(f"ctest: no test ran in {build_dir}")
    if rc != 0 and failed == 0:
        print(f"ctest: exit status {rc}")
    print(f"ctest: {passed} passed, {failed} failed")
    return 0 if passed > 0 and failed == 0 and rc == 0 else 1


# Tiny projects: (name, CMake lines, expected exit status, expected summary line).
CASES = [
    ("no tests", "", 1, "ctest: 0 passed, 0 failed"),
    ("one test passes", "add_test(NAME ok COMMAND ${CMAKE_COMMAND} -E true)", 0, "ctest: 1 passed, 0 failed"),
    ("one fails", "add_test(NAME ok COMMAND ${CMAKE_COMMAND} -E true)\n"
                  "add_test(NAME bad COMMAND ${CMAKE_COMMAND} -E false)", 1, "ctest: 1 passed, 1 failed"),
    ("skip return code", "add_test(NAME ok COMMAND ${CMAKE_COMMAND} -E true)\n"
                         "add_test(NAME skip COMMAND sh -c \"exit 77\")\n"
                         "set_tests_properties(skip PROPERTIES SKIP_RETURN_CODE 77)", 1, "ctest: 1 passed, 1 failed"),
    ("GTEST_SKIP output", "add_test(NAME skip COMMAND sh -c \"echo '[  SKIPPED ] T.t'\")\n"
                          "set_tests_properties(skip PROPERTIES SKIP_REGULAR_EXPRESSION \"\\\\[  SKIPPED \\\\]\")",
     1, "ctest: 0 passed, 1 failed"),
    ("missing executable", "add_test(NAME gone COMMAND /nonexistent/test)", 1, "ctest: 0 passed, 1 failed"),
    ("disabled", "add_test(NAME off COMMAND ${CMAKE_COMMAND} -E true)\n"
                 "set_tests_properties(off PROPERTIES DISABLED TRUE)", 1, "ctest: 0 passed, 1 failed"),
]


def self_test():
    passed = failed = 0
    for name, tests, want_rc, want_line in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            with open(os.path.join(tmp, "CMakeLists.txt"), "w") as f:
                f.write(f"cmake_minimum_required(VERSION 3.22)\nproject(t NONE)\nenable_testing()\n{tests}\n")
            subprocess.run(["cmake", "-S", tmp, "-B", os.path.join(tmp, "b")], check=True,
                           capture_output=True)
            p = subprocess.run([sys.executable, os.path.abspath(__file__), os.path.join(tmp, "b")],
                               capture_output=True, text=True)
        last = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else ""
        ok = p.returncode == want_rc and last == want_line
        print(f"  {'ok  ' if ok else 'FAIL'} {name}: exit {p.returncode}, '{last}' "
              f"(expected exit {want_rc}, '{want_line}')")
        passed += ok
        failed += not ok
    print(f"run-ctest self-test: {passed} passed, {failed} failed")
    return 0 if failed == 0 and passed > 0 else 1


if __name__ == "__main__":
    if sys.argv[1:] == ["--self-test"]:
        sys.exit(self_test())
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    sys.exit(run(sys.argv[1], sys.argv[2:]))
