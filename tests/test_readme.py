"""The README's Python examples run as written."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) >= 3
    namespace = {"mu_rel": np.array([[3.0, 1.0], [0.5, 0.2]]), "cov": np.eye(2), "radius": 2.0}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102
    assert namespace["episode"].summary["tracker"] == "ukf"
    assert namespace["mine"].summary["tracker"] == "raw" and namespace["mine"].summary["steps"] > 0
    assert np.all((namespace["p"] >= 0) & (namespace["p"] <= 1))
