"""Print the README's Quick start command: ``run`` (first fenced block) or ``test`` (second)."""

import re
import sys
from pathlib import Path

text = Path(__file__).resolve().parent.parent.joinpath("README.md").read_text()
section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
blocks = re.findall(r"```(?:bash|sh)?\n(.*?)```", section, re.S)
if len(blocks) != 2:
    sys.exit(f"README Quick start must have exactly two fenced blocks, found {len(blocks)}")
print(blocks[{"run": 0, "test": 1}[sys.argv[1]]].strip())
