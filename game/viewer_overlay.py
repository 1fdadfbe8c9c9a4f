"""The viewer's text overlays (HUD, hierarchy panel, help), laid out by the window's size so they never overlap.

The HUD sits at the bottom and wraps to the window's width. The help (H) takes the top right; the
hierarchy panel (with the joints shown) the top left, as a tree indented by depth, scrolled to keep the
selected joint in view and cut to the height left above the HUD. When the window is too narrow for both,
the help hides the panel while it is up; when it is too small for the help, the help stays hidden. Small
windows get a smaller font.
"""

from __future__ import annotations

import numpy as np

MARGIN = 8
GAP = 8

HELP = """Space  play / pause
<- ->  step one frame (paused)
+ -  playback speed
N P  next / previous clip
T  texture    B  joints    X  x-ray    M  mesh
Tab  next joint    F  frame the whole clip
K  linear / dual-quaternion skinning
G  the selected joint's weights as a heat map
[ ]  pick a morph target    , .  its weight -/+ 0.1
mouse: left orbit, right/middle pan, wheel zoom
W A S D Q E  move the camera
Shift + arrows  move the character
H  hide this help"""


def tree_order(parents: np.ndarray) -> list[tuple[int, int]]:
    """(joint, depth) in depth-first order: every joint right under its parent, siblings in file order."""
    children: dict[int, list[int]] = {}
    for j, p in enumerate(parents):
        children.setdefault(int(p), []).append(j)
    out: list[tuple[int, int]] = []
    stack = [(j, 0) for j in reversed(children.get(-1, []))]
    while stack:
        j, depth = stack.pop()
        out.append((j, depth))
        stack.extend((c, depth + 1) for c in reversed(children.get(j, [])))
    return out


def panel_lines(names: list[str], parents: np.ndarray, selected: int | None, rows: int) -> list[str]:
    """The hierarchy as indented lines, at most ``rows`` of them, scrolled so the selected joint shows."""
    order = tree_order(parents)
    lines = [("> " if j == selected else "  ") + "  " * depth + names[j] for j, depth in order]
    if len(lines) <= rows:
        return lines
    rows = max(rows, 3)
    at = next((k for k, (j, _) in enumerate(order) if j == selected), 0)
    start = min(max(at - (rows - 2) // 2, 0), len(lines) - (rows - 2))
    shown = lines[start:start + rows - 2]
    above = [f"  ... {start} above"] if start else []
    below = len(lines) - start - len(shown)
    return [*above, *shown, *([f"  ... {below} below"] if below else [])]


def overlaps(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


class ViewerOverlay:
    """Labels for the HUD, panel and help; :meth:`layout` places them for a window size, :meth:`draw` draws."""

    def __init__(self, character, options):
        import pyglet
        self.character, self.options = character, options
        self.hud = pyglet.text.Label("", multiline=True, width=400, font_size=10, anchor_y="bottom")
        self.panel = pyglet.text.Label("", multiline=True, width=360, font_size=9, anchor_y="top")
        self.help = pyglet.text.Label(HELP, multiline=True, width=330, font_size=10, anchor_y="top")
        self.show_help = False
        self.visible: dict[str, object] = {}

    @staticmethod
    def _line_height(label) -> float:
        return label.font_size * 1.6

    def layout(self, width: int, height: int, hud_text: str) -> None:
        small = width < 640 or height < 400
        for label, size in ((self.hud, 10), (self.panel, 9), (self.help, 10)):
            label.font_size = size - 2 if small else size
        self.hud.width = max(width - 2 * MARGIN, 50)
        self.hud.text = hud_text
        self.hud.x, self.hud.y = MARGIN, MARGIN
        top = height - MARGIN
        room = top - (MARGIN + self.hud.content_height + GAP)  # the height above the HUD
        self.visible = {"hud": self.hud}
        help_width = 270 if small else 330
        self.help.width = help_width
        help_fits = self.show_help and self.help.content_height <= room and help_width + 2 * MARGIN <= width
        if help_fits:
            self.help.x, self.help.y = width - MARGIN - help_width, top
            self.visible["help"] = self.help
        if self.options.joints_shown and room > 3 * self._line_height(self.panel):
            panel_width = min(360, width - 2 * MARGIN - ((help_width + GAP) if help_fits else 0))
            if panel_width >= 120:
                self.panel.width = panel_width
                rows = int(room // self._line_height(self.panel))
                self.panel.text = self.panel_text(rows)
                while self.panel.content_height > room and rows > 2:  # the font's real lines run taller
                    rows -= 1
                    self.panel.text = self.panel_text(rows)
                self.panel.x, self.panel.y = MARGIN, top
                self.visible["panel"] = self.panel

    def panel_text(self, rows: int) -> str:
        """The panel's text in ``rows`` lines: the tree, and the selected joint's positions last."""
        c, sel = self.character, self.options.selected
        lines = panel_lines(c.skeleton.names, c.skeleton.parents, sel, max(rows - (1 if sel is not None else 0), 1))
        if sel is not None:
            joint = c.joints[sel]
            lines.append(f"local {np.round(joint.position, 1).tolist()}  world {np.round(joint.world_position, 1).tolist()}")
        return "\n".join(lines)

    def rects(self) -> dict[str, tuple[float, float, float, float]]:
        """Each visible label's box (x0, y0, x1, y1), y up from the window's bottom."""
        out = {}
        for name, label in self.visible.items():
            x0 = label.x
            y0 = label.y if label.anchor_y == "bottom" else label.y - label.content_height
            out[name] = (x0, y0, x0 + label.content_width, y0 + label.content_height)
        return out

    def draw(self) -> None:
        for label in self.visible.values():
            label.draw()
