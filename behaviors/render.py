"""Pictures of a behavior tree: Graphviz ``.dot`` text (py_trees) and PNG/SVG drawn with matplotlib.

Rendering needs no robot and no Graphviz binary: the layout is a simple tidy tree (leaves spaced
evenly, parents centred over their children), nodes shaped by kind and coloured by last status.
"""

from __future__ import annotations

from pathlib import Path

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status

STATUS_COLOURS = {Status.SUCCESS: "#9be39b", Status.FAILURE: "#f29b9b", Status.RUNNING: "#f7e08a", Status.INVALID: "#ececec"}


def _kind(node: Behaviour) -> str:
    if isinstance(node, py_trees.composites.Sequence):
        return "sequence"
    if isinstance(node, py_trees.composites.Selector):
        return "selector"
    if isinstance(node, py_trees.composites.Parallel):
        return "parallel"
    if isinstance(node, py_trees.decorators.Decorator):
        return "decorator"
    return "leaf"


def _layout(root: Behaviour) -> dict:
    """(x, depth) per node id: leaves at consecutive x, parents at their children's mean."""
    pos: dict = {}
    next_x = [0.0]

    def place(node: Behaviour, depth: int) -> float:
        if not node.children:
            x = next_x[0]
            next_x[0] += 1.0
        else:
            xs = [place(c, depth + 1) for c in node.children]
            x = sum(xs) / len(xs)
        pos[node.id] = (x, depth)
        return x

    place(root, 0)
    return pos


def render_tree(root: Behaviour, out_dir: str | Path, name: str = "tree", show_status: bool = False) -> list[Path]:
    """Write ``<name>.dot``, ``<name>.png`` and ``<name>.svg`` under ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dot_path = out / f"{name}.dot"
    dot_path.write_text(py_trees.display.dot_tree(root).to_string())

    pos = _layout(root)
    nodes = list(root.iterate())
    width = max(x for x, _ in pos.values()) + 1
    depth = max(d for _, d in pos.values()) + 1
    fig, ax = plt.subplots(figsize=(max(8.0, 1.35 * width), 1.3 * depth + 0.6))
    for node in nodes:
        x, d = pos[node.id]
        for child in node.children:
            cx, cd = pos[child.id]
            ax.plot([x, cx], [-d, -cd], color="0.55", lw=1.0, zorder=1)
    symbol = {"sequence": "→ ", "selector": "? ", "parallel": "⇉ ", "decorator": "◇ ", "leaf": ""}
    for node in nodes:
        x, d = pos[node.id]
        kind = _kind(node)
        colour = STATUS_COLOURS[node.status] if show_status else ("#cfe0f7" if kind != "leaf" else "#ffffff")
        box = "round,pad=0.3" if kind == "leaf" else "square,pad=0.3"
        ax.text(x, -d, symbol[kind] + node.name, ha="center", va="center", fontsize=8, zorder=2,
                bbox=dict(boxstyle=box, fc=colour, ec="0.3"))
    ax.set_xlim(-0.8, width - 0.2)
    ax.set_ylim(-depth + 0.4, 0.6)
    ax.axis("off")
    title = "PGS clearing mission" + (" (green success, red failure, yellow running)" if show_status else
                                      "  (→ sequence, ? selector)")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    paths = [dot_path]
    for ext in ("png", "svg"):
        p = out / f"{name}.{ext}"
        fig.savefig(p, dpi=110)
        paths.append(p)
    plt.close(fig)
    return paths
