"""The `vena` CLI the tests compare the module with: $VENA_BIN, or the workspace's build."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _binary():
    given = os.environ.get("VENA_BIN")
    candidates = [Path(given)] if given else [ROOT / "target" / "debug" / "vena", ROOT / "target" / "release" / "vena"]
    for c in candidates:
        if c.is_file():
            return str(c)
    raise RuntimeError(
        f"no vena binary at {', '.join(map(str, candidates))}: `cargo build -p vena` or set VENA_BIN"
    )


class Cli:
    """Runs `vena ARGS` in a folder."""

    def __init__(self, binary, cwd):
        self.binary = binary
        self.cwd = cwd

    def run(self, *args, ok=True):
        out = subprocess.run([self.binary, *map(str, args)], cwd=self.cwd, capture_output=True, text=True)
        if ok:
            assert out.returncode == 0, (args, out.stderr)
        return out

    def json(self, *args):
        return json.loads(self.run(*args).stdout)

    def error(self, *args):
        """The message of a refused command (exit 2), as the CLI prints it after `error: `."""
        out = self.run(*args, ok=False)
        assert out.returncode == 2, (args, out.returncode, out.stderr)
        assert out.stderr.startswith("error: "), out.stderr
        return out.stderr[len("error: "):].rstrip("\n")


@pytest.fixture
def cli(tmp_path):
    return Cli(_binary(), tmp_path)
