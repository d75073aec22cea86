"""Write an arm's link-mass file (armctl/data/physics/<arm>.toml) from a URDF's <inertial>.

    python3 tools/import_inertials.py robot.urdf --joint shoulder_pan=joint1 ... \\
        --header "source: ..." > armctl/data/physics/myarm.toml

``--joint CONFIG=URDF`` maps each config joint (and the gripper) to the URDF joint that moves
it (default: the same name). ``--mass NAME=KG`` rescales one lumped link to a measured mass
(its inertia scales with it: same shape, same density). A ``.xacro`` file is flattened first:
``$(arg x)`` takes the arg's default, ``${...}`` arithmetic (with ``pi``) is evaluated,
``<xacro:if>``/``<xacro:unless>`` follow their value, macro parameters take their defaults.
"""

from __future__ import annotations

import argparse
import ast
import math
import operator
import re
import sys
from pathlib import Path

from armctl.sim.physics.inertia import LinkInertia, to_toml, urdf_inertials

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.USub: operator.neg, ast.UAdd: operator.pos}


def _arith(expr: str, names: dict[str, float]) -> float:
    """Evaluate number arithmetic with ``pi``, ``names`` and ``radians()``."""
    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and (node.id == "pi" or node.id in names):
            return math.pi if node.id == "pi" else names[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id == "radians" and len(node.args) == 1:
            return math.radians(ev(node.args[0]))
        raise ValueError(f"xacro expression not understood: {expr!r}")
    return ev(ast.parse(expr, mode="eval").body)


def flatten_xacro(text: str) -> str:
    """The URDF a xacro file gives with every argument and parameter at its default."""
    args = dict(re.findall(r'<xacro:arg\s+name="([^"]+)"\s+default\s*=\s*"([^"]*)"', text))
    for params in re.findall(r'<xacro:macro[^>]*params="([^"]*)"', text):
        for name, default in re.findall(r"(\w+)=\s*'([^']*)'", params):
            text = text.replace("${" + name + "}", default)
    text = re.sub(r"\$\(arg (\w+)\)", lambda m: args.get(m.group(1), ""), text)

    def cond(m: re.Match[str]) -> str:
        value = m.group(2).strip().lower() in ("true", "1")
        return m.group(3) if value == (m.group(1) == "if") else ""
    pattern = re.compile(r'<xacro:(if|unless)\s+value="([^"]*)"\s*>'
                         r"((?:(?!<xacro:(?:if|unless)).)*?)</xacro:\1>", re.S)
    while pattern.search(text):
        text = pattern.sub(cond, text)
    names: dict[str, float] = {}
    for name, value in re.findall(r'<xacro:property\s+name="(\w+)"\s+value="([^"$]*)"', text):
        try:
            names[name] = float(value)
        except ValueError:
            continue  # a string property: not arithmetic
    def number(m: re.Match[str]) -> str:
        try:
            return repr(_arith(m.group(1), names))
        except (ValueError, SyntaxError):
            return ""  # a string expression (mesh paths): nothing the inertials need
    text = re.sub(r"\$\{([^}]*)\}", number, text)
    text = re.sub(r"</?xacro:[^>]*>", "", text)
    return re.sub(r"<xacro:[^>]*/>", "", text)


def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"{what} takes NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k] = v
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf", type=Path)
    ap.add_argument("--joint", action="append", default=[], metavar="CONFIG=URDF")
    ap.add_argument("--mass", action="append", default=[], metavar="NAME=KG")
    ap.add_argument("--header", default="", help="comment lines on top (source, licence)")
    a = ap.parse_args(argv)
    text = a.urdf.read_text(encoding="utf-8")
    if a.urdf.suffix == ".xacro":
        text = flatten_xacro(text)
    links = urdf_inertials(text, _pairs(a.joint, "--joint"))
    for name, kg in _pairs(a.mass, "--mass").items():
        old = links[name]
        k = float(kg) / old.mass
        links[name] = LinkInertia(float(kg), old.com, tuple(v * k for v in old.inertia))  # type: ignore[arg-type]
    sys.stdout.write(to_toml(links, a.header.replace("\\n", "\n")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
