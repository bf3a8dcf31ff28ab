"""The measuring wizard's estimate: every measured value with its standard deviation in a table (the ones the
poses do not fix yet in yellow), a line of how the uncertainty shrank over the last estimates, and the advice
which poses to add (or why there is no estimate)."""

from __future__ import annotations

import numpy as np
from PyQt6.QtCore import Qt
from PyQt6.QtWidgets import QHeaderView, QLabel, QTableWidget, QTableWidgetItem, QVBoxLayout, QWidget


def uncertainty_numbers(result):
    """(median bone std, worst bone std) in % of the height and the worst focal std in %: what shrinks."""
    bones = result.bone_std_m[result.bone_length_m > 0] / result.puppet.height_m * 100
    focal = max(s / c.focal_px * 100 for s, c in zip(result.focal_std_px, result.cameras))
    return float(np.median(bones)), float(bones.max()), float(focal)


def uncertainty_line(result):
    """The estimate's uncertainty in a line: bones (median, worst), focal lengths, how many are not fixed."""
    median, worst, focal = uncertainty_numbers(result)
    return (f"{result.n_pose_sets} poses: bones +-{median:.2f} % of the height (worst {worst:.2f} %), "
            f"focal lengths +-{focal:.2f} %, {len(result.unconstrained)} estimates not fixed")


def history_line(results):
    """The median bone uncertainty of the last few estimates (oldest first), then the newest in full."""
    earlier = results[-5:-1]
    before = (f"bone uncertainty after {', '.join(str(x.n_pose_sets) for x in earlier)} poses: "
              f"{', '.join(f'{uncertainty_numbers(x)[0]:.2f}' for x in earlier)} %; now " if earlier else "")
    return before + uncertainty_line(results[-1])


def advice_text(result):
    """What is not fixed yet and which pose to add, or that everything is."""
    if not result.unconstrained:
        return f"Every estimate is fixed (RMS {result.rms_px:.2f} px): Save and Use."
    seen, lines = set(), []
    for e in result.unconstrained:
        if e.advice not in seen:
            seen.add(e.advice)
            names = [x.name for x in result.unconstrained if x.advice == e.advice]
            lines.append(f"{e.advice} ({', '.join(names[:3])}{', ...' if len(names) > 3 else ''})")
    return (f"{len(result.unconstrained)} estimate(s) not fixed yet (RMS {result.rms_px:.2f} px). To add: "
            + "; ".join(lines[:4]))


class EstimateView(QWidget):
    """``table``, ``history`` and ``advice`` of the newest estimate; :meth:`show_results`, :meth:`show_error`."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.table = QTableWidget(0, 4)
        self.table.setHorizontalHeaderLabels(["estimate", "value", "+-", ""])
        self.table.horizontalHeader().setSectionResizeMode(0, QHeaderView.ResizeMode.Stretch)
        self.table.verticalHeader().setVisible(False)
        self.table.verticalHeader().setDefaultSectionSize(self.fontMetrics().height() + 6)
        self.history = QLabel("")
        self.history.setWordWrap(True)
        self.history.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.advice = QLabel("")
        self.advice.setWordWrap(True)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.table, 1)
        layout.addWidget(self.history)
        layout.addWidget(self.advice)

    def show_results(self, results):
        """The newest of ``results`` (successful estimates, oldest first); nothing when empty."""
        self.table.setRowCount(0)
        if not results:
            self.history.setText("")
            self.advice.setText("")
            return
        r = results[-1]
        self.table.setRowCount(len(r.estimates))
        for row, e in enumerate(r.estimates):
            cells = (e.name, f"{e.value:.4g} {e.unit}", f"{e.std:.2g}", "" if e.constrained else "not fixed")
            for col, text in enumerate(cells):
                item = QTableWidgetItem(text)
                if not e.constrained:
                    item.setForeground(Qt.GlobalColor.darkYellow)
                self.table.setItem(row, col, item)
        self.history.setText(history_line(results))
        self.advice.setText(advice_text(r))

    def show_error(self, text):
        """Why there is no estimate (the table keeps the last one, greyed by the message)."""
        self.advice.setText(f"<b style='color:#d33'>No estimate:</b> {text}")
