#!/usr/bin/env python3
"""Fails when a crate linked into jawcad has a licence outside the permissive allow-list.

    python3 tools/check_licenses.py        (run by .ci/run)

Reads `cargo metadata` for the workspace (normal and build dependencies of every member; dev-dependencies are
test-only and not linked into the shipped binary, but they are checked too). An SPDX expression passes when
some alternative of it ("A OR B") consists only of allowed licences ("A AND B", "A WITH exception").
"""
import json
import re
import subprocess
import sys

ALLOWED = {
    "MIT", "MIT-0", "Apache-2.0", "Apache-2.0 WITH LLVM-exception", "BSD-2-Clause", "BSD-3-Clause", "0BSD",
    "Zlib", "ISC", "MPL-2.0", "Unicode-3.0", "Unicode-DFS-2016", "Unlicense", "CC0-1.0", "BSL-1.0", "BlueOak-1.0.0",
    "CDLA-Permissive-2.0",
}


def ok(expr):
    expr = expr.replace("/", " OR ").replace("(", " ").replace(")", " ")
    for alt in re.split(r"\s+OR\s+", expr):
        parts = [p.strip() for p in re.split(r"\s+AND\s+", alt)]
        if all(p in ALLOWED or p.split(" WITH ")[0] in ALLOWED for p in parts if p):
            return True
    return False


def main():
    meta = json.loads(subprocess.check_output(["cargo", "metadata", "--format-version", "1", "--locked"]))
    ws = set(meta["workspace_members"])
    bad = []
    for p in meta["packages"]:
        if p["id"] in ws:
            continue
        lic = p.get("license")
        if not lic or not ok(lic):
            bad.append(f"{p['name']} {p['version']}: {lic!r}")
    if bad:
        print("licence check failed (not in the permissive allow-list):")
        for b in bad:
            print("  " + b)
        sys.exit(1)
    print(f"licence check: {len(meta['packages']) - len(ws)} dependencies, all permissive")


if __name__ == "__main__":
    main()
