"""The status / inspector panel: the shots of a held pose being taken, how the live fit is doing (in shot mode the
joint fit of the shots and the live frame), per-joint uncertainty, the cameras' state, and (with one camera) the
solver's alternative poses to pick from."""

from __future__ import annotations

import math

import numpy as np
from PyQt6.QtCore import pyqtSignal
from PyQt6.QtWidgets import QLabel, QTableWidget, QTableWidgetItem, QVBoxLayout, QWidget

from .alternatives import AlternativesView
from .shots_strip import ShotsStrip
from puppetcam.compiled import first_run_note
from puppetcam.pipeline.review import BAD, GOOD, assess

_STYLE = {GOOD: "color: #1a7f1a;", "warn": "color: #b36b00; font-weight: bold;",
          BAD: "color: #c00000; font-weight: bold;"}


class StatusPanel(QWidget):
    """Shows a Packet's fit. ``hypothesis_chosen(int)`` when the animator picks an alternative pose."""

    hypothesis_chosen = pyqtSignal(int)

    def __init__(self, puppet, parent=None, *, state=None):
        super().__init__(parent)
        self.puppet = puppet
        self.verdict = assess(None, puppet)
        layout = QVBoxLayout(self)
        self.summary = QLabel("waiting for the first fit")
        self.summary.setObjectName("summary")
        note = first_run_note()  # the solver process compiles the kernels before its first fit
        self.warning = QLabel(self.verdict.text if note is None else f"{self.verdict.text} ({note})")
        self.warning.setWordWrap(True)
        self.warning.setStyleSheet(_STYLE[BAD])
        self.cameras = QLabel("")
        self.cameras.setWordWrap(True)
        self.joints = QTableWidget(len(puppet.joints), 2)
        self.joints.setHorizontalHeaderLabels(["+/- mm", "+/- deg"])
        self.joints.setToolTip("how well each joint is known: its position relative to the pelvis (mm), and its "
                               "angles (deg; a straight limb's twist shows large here, though nothing moves)")
        self.joints.horizontalHeader().setStretchLastSection(True)
        self.joints.verticalHeader().setDefaultSectionSize(20)
        self.joints.setVerticalHeaderLabels([j.name for j in puppet.joints])
        for i in range(len(puppet.joints)):
            for col in range(2):
                self.joints.setItem(i, col, QTableWidgetItem("-"))
        self.alternatives_label = QLabel("alternative poses (one camera)")
        self.alternatives = AlternativesView(puppet, state=state)
        self.alternatives.picked.connect(self.hypothesis_chosen)
        self.shots = ShotsStrip(puppet, state=state)
        for w in (self.shots, self.summary, self.warning, self.cameras, QLabel("per-joint uncertainty"), self.joints,
                  self.alternatives_label, self.alternatives):
            layout.addWidget(w)
        self._show_hypotheses(())

    @property
    def chosen(self):
        """The picked hypothesis (what Capture keys; the view state's ``hypothesis``)."""
        return self.alternatives.chosen

    def show_packet(self, packet, *, fps=math.nan):
        fit = packet.fit
        r = fit.result
        self.verdict = assess(fit, self.puppet)
        if r is None:
            self.summary.setText(f"frame {fit.index}: no solve")
        else:
            self.summary.setText(f"frame {fit.index}  RMS {r.rms_px:.2f} px  iterations {r.iterations}  "
                                 f"{'rig locked' if fit.locked else 'free views'}  {fps:.0f} fps")
        self.warning.setText(self.verdict.text)
        self.warning.setStyleSheet(_STYLE[self.verdict.level])
        self.show_status(packet.status, packet.skew_s)
        for col, values in enumerate((None if r is None else r.joint_std_mm, None if r is None else r.joint_std_deg)):
            std = None if values is None else np.asarray(values, dtype=float)
            for i in range(len(self.puppet.joints)):
                item = self.joints.item(i, col)
                text = "-" if std is None or not np.isfinite(std[i]) else f"{std[i]:.1f}"
                if item.text() != text:
                    item.setText(text)
        self._show_hypotheses(() if r is None else r.hypotheses)

    def show_status(self, status, skew_s=math.nan):
        lines = []
        for s in status:
            state = s.state if not s.reason else f"{s.state}: {s.reason}"
            lines.append(f"{s.camera_id}: {state}; frames {s.frames}, dropped {s.dropped}, missing {s.missing}")
        if math.isfinite(skew_s):
            lines.append(f"skew {skew_s * 1000:.1f} ms")
        self.cameras.setText("\n".join(lines))
        bad = any(s.state in ("disconnected", "lost") for s in status)
        self.cameras.setStyleSheet(_STYLE[BAD] if bad else "")

    def _show_hypotheses(self, hypotheses):
        self.alternatives.set_hypotheses(hypotheses)
        several = len(self.alternatives.joints) > 1  # one hypothesis (two cameras seeing it all): nothing to pick
        if several:
            one = len(hypotheses[0].views) == 1
            self.alternatives_label.setText("alternative poses (one camera)" if one else
                                            "alternative poses (limbs only one camera sees)")
        if several != self.alternatives.isVisibleTo(self) or several != self.alternatives_label.isVisibleTo(self):
            self.alternatives_label.setVisible(several)
            self.alternatives.setVisible(several)
