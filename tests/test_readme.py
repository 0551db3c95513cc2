"""The README's Python examples run as written: every ```python block, each in a fresh namespace.

Each block checks its own result (an `assert` on what it flew), so a block that runs but flies the wrong
thing fails too. The blocks fly a few seconds at `speed=0`; the first one in a process compiles the kernels.
"""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"
BLOCKS = re.findall(r"^```python\n(.*?)^```$", README.read_text(encoding="utf-8"), flags=re.S | re.M)


def test_readme_has_its_examples():
    """One flight and one fleet: a README that lost a block must not pass by running fewer."""
    assert len(BLOCKS) >= 2
    assert any("fly(" in block for block in BLOCKS) and any("fly_fleet(" in block for block in BLOCKS)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_block_runs(index, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # anything a block writes stays in the test's own folder
    exec(compile(BLOCKS[index], f"README.md, python block {index}", "exec"), {"__name__": f"readme_{index}"})
    assert capsys.readouterr().out.strip(), "a README example should print what it shows"
