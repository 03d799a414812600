#!/usr/bin/env python3
"""The workspace's rust-version is a true minimum.

It must be at least every dependency's declared rust-version (cargo metadata) and at least
1.88, the release that stabilised the let-chains the code uses (edition 2024). Clippy's
`incompatible_msrv` lint (on in `cargo clippy -D warnings`) reads the same rust-version and
fails on any standard-library API newer than it. When a Rust 1.88 toolchain can be installed,
.ci/run also builds the workspace with it.
"""
import json
import subprocess
import sys

# The newest language feature the code relies on: let-chains, Rust 1.88.
LANGUAGE_MINIMUM = (1, 88)


def version(text):
    return tuple(int(x) for x in text.split(".")[:2])


meta = json.loads(
    subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--locked"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
)
members = set(meta["workspace_members"])
ours = {p["rust_version"] for p in meta["packages"] if p["id"] in members}
if len(ours) != 1 or None in ours:
    sys.exit(f"msrv: every workspace crate must inherit one rust-version, found {sorted(map(str, ours))}")
declared = version(ours.pop())
problems = []
if declared < LANGUAGE_MINIMUM:
    problems.append(f"the code uses let-chains (Rust {'.'.join(map(str, LANGUAGE_MINIMUM))})")
for p in meta["packages"]:
    rv = p.get("rust_version")
    if p["id"] not in members and rv and version(rv) > declared:
        problems.append(f"{p['name']} {p['version']} needs Rust {rv}")
if problems:
    sys.exit(f"msrv: rust-version {'.'.join(map(str, declared))} is too low: " + "; ".join(problems))
print(f"msrv: rust-version {'.'.join(map(str, declared))} covers the code and every dependency")
