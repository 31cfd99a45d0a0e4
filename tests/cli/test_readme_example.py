"""The Python example of README.md runs as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_has_one_python_example():
    assert len(python_blocks(README.read_text(encoding="utf-8"))) == 1


def test_readme_example_runs(capsys):
    (code,) = python_blocks(README.read_text(encoding="utf-8"))
    namespace = {"__name__": "readme_example"}
    exec(compile(code, str(README), "exec"), namespace)
    command = namespace["command"]
    assert command.ok, command.status
    assert command.tau.shape == (namespace["robot"].na,)
    assert "OPTIMAL" in capsys.readouterr().out
