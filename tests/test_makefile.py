"""The Makefile's recipes, as the README's two commands run them."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_recipes_write_bytecode_where_the_shell_says_not_to():
    # Why the Makefile unexports it: the comment above its `unexport`.
    probe = 'jawlab-probe-env: ; @echo "[$${PYTHONDONTWRITEBYTECODE-}]"'
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    out = subprocess.run(["make", "-s", "--no-print-directory", "-C", str(ROOT),
                          f"--eval={probe}", "jawlab-probe-env"],
                         env=env, capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
