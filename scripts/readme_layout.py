"""The README's layout block, drawn from the tree: every layer of the package in
flexarm_mj.LAYERS order, each module with the first sentence of its docstring.

    python scripts/readme_layout.py [--readme]

tests/project/test_readme.py draws it again and compares.
"""

import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WIDTH = 110


_ABBREVIATIONS = ("Eq", "Eqs", "Sec", "Secs", "Fig", "Figs", "e.g", "i.e", "vs")


def first_sentence(path: Path) -> str:
    """The docstring's text up to its first full stop or colon outside parentheses (not the
    full stop of an abbreviation such as "Eq.")."""
    text = " ".join((ast.get_docstring(ast.parse(path.read_text())) or "").split())
    depth = 0
    for i, c in enumerate(text):
        depth += (c == "(") - (c == ")")
        at_end = i + 1 == len(text) or text[i + 1] == " "
        if depth == 0 and c in ".:" and at_end and not text[:i].endswith(_ABBREVIATIONS):
            return text[:i]
    return text.rstrip(".")


def render() -> str:
    sys.path.insert(0, str(ROOT))
    import flexarm_mj

    pkg = ROOT / "flexarm_mj"
    lines = ["flexarm_mj/"]
    for layer in flexarm_mj.LAYERS:
        path = pkg / f"{layer}.py"
        if path.exists():
            lines.append(_entry(f"  {layer}.py", first_sentence(path)))
            continue
        lines.append(_entry(f"  {layer}/", first_sentence(pkg / layer / "__init__.py")))
        for sub in sorted((pkg / layer).rglob("*.py")):
            if sub.name != "__init__.py":
                lines.append(_entry(f"    {sub.relative_to(pkg / layer)}", first_sentence(sub)))
    lines += [_entry("models/", "the MJCF models (open scene.xml in MuJoCo's viewer), shipped as flexarm_mj/models/"),
              _entry("scripts/", "developer scripts: the test suite's timing (bench_tests.py), the README's numbers, "
                     "figures and tables from runs, studies/*.toml"),
              _entry("tests/", "one folder per layer (tests/model/, tests/storage/, ...); tests/project/: the package")]
    return "\n".join(lines)


def _entry(name: str, text: str) -> str:
    pad = 26
    head = name.ljust(pad)
    room = WIDTH - pad
    words, out, line = text.split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > room:
            out.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    out.append(line)
    return "\n".join([head + out[0]] + [" " * pad + rest for rest in out[1:]])


def block() -> str:
    return "```\n" + render() + "\n```"


if __name__ == "__main__":
    text = block()
    if "--readme" in sys.argv:
        readme = ROOT / "README.md"
        s = readme.read_text()
        new = re.sub(r"(<!-- bench:layout -->\n).*?(<!-- /bench:layout -->)", lambda m: m.group(1) + text + "\n" + m.group(2),
                     s, flags=re.S)
        readme.write_text(new)
    print(text)
