"""The solver settings panel: one editor per :class:`~toonrig.core.config.Config` field."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from PySide6.QtCore import Qt
from PySide6.QtGui import QDoubleValidator
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QCheckBox,
    QDoubleSpinBox,
    QFormLayout,
    QFrame,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QProgressBar,
    QPushButton,
    QScrollArea,
    QSpinBox,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from toonrig.core.config import DEFAULT_CONFIG, Config

#: The settings an animator changes, in order: (field, label, minimum, maximum, step, tooltip).
MAIN_FIELDS: tuple[tuple[str, str, float, float, float, str], ...] = (
    ("samples_per_curve", "Samples per curve", 1, 64, 1,
     "Points sampled on each curve (more: finer handles, slower)."),
    ("iterations", "Iterations", 1, 50, 1, "Rounds of labelling and re-fitting (thesis 4.8)."),
    ("smooth_weight", "Smoothness weight", 0, 10000, 1,
     "Potts weight between neighbouring samples (eq. 4.5): higher gives bigger clusters."),
    ("reliable_weight", "Reliable weight", 0, 10000, 10,
     "Weight of neighbours within one frame (eq. 4.9)."),
    ("unreliable_weight", "Unreliable weight", 0, 10000, 1,
     "Weight of matched pairs across the frames (eq. 4.9)."),
    ("label_cost", "Label cost", 0, 100000, 50,
     "Cost per handle in use: higher gives fewer handles."),
    ("seed", "Seed", 0, 2**31 - 1, 1, "Random seed (same seed, same result)."),
)

#: Fields never shown (limits on input size are not solver settings).
HIDDEN_FIELDS = frozenset({"max_file_bytes", "max_curves", "max_samples", "max_nesting_depth",
                           "max_inbetweens"})

#: Generic ranges for the advanced editors.
INT_RANGE = (0, 2**31 - 1)


class FloatEdit(QLineEdit):
    """A float editor that keeps any value exactly (``1e-12`` as well as ``2.5``)."""

    def __init__(self, value: float) -> None:
        super().__init__()
        validator = QDoubleValidator()
        validator.setNotation(QDoubleValidator.Notation.ScientificNotation)
        self.setValidator(validator)
        self.setValue(value)

    def value(self) -> float:
        """The number typed (``ValueError`` if it is not one)."""
        try:
            return float(self.text())
        except ValueError:
            raise ValueError(f"{self.objectName()} must be a number") from None

    def setValue(self, value: float) -> None:  # noqa: N802 (Qt-style name, like spin boxes)
        """Show a number (shortest exact form)."""
        self.setText(repr(float(value)))

#: Height (pixels) the advanced settings' scroll area keeps at least when shown.
ADVANCED_MIN_HEIGHT = 160

#: Default "Show each step" interval: at most one picture of the forming clusters per this many
#: ms (the solver never waits for the display).
DEFAULT_STEP_DELAY_MS = 60


class TextEdit(QLineEdit):
    """An editor for a string setting (``value`` / ``setValue`` like the spin boxes)."""

    def value(self) -> str:
        return self.text().strip()

    def setValue(self, value: str) -> None:  # noqa: N802 (Qt-style name, like spin boxes)
        self.setText(str(value))


class ConfigPanel(QWidget):
    """Solver settings, Run / Cancel buttons and the progress bar.

    ``config()`` builds a validated :class:`Config` from the editors (``ValueError`` if the
    combination is invalid); ``values()`` / ``set_values()`` save and restore them.
    """

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.editors: dict[str, QAbstractSpinBox | QCheckBox | QLineEdit] = {}
        layout = QVBoxLayout(self)

        main = QGroupBox("Solver")
        form = QFormLayout(main)
        for name, label, lo, hi, step, tip in MAIN_FIELDS:
            default = getattr(DEFAULT_CONFIG, name)
            editor = self._editor(default, lo, hi, step)
            editor.setToolTip(tip)
            editor.setObjectName(name)
            self.editors[name] = editor
            form.addRow(label, editor)
        self.step_delay = QSpinBox()
        self.step_delay.setRange(0, 2000)
        self.step_delay.setSingleStep(20)
        self.step_delay.setSuffix(" ms")
        self.step_delay.setValue(DEFAULT_STEP_DELAY_MS)
        self.step_delay.setToolTip("Show the clusters as they form, at most one picture per this "
                                   "many ms (0: every step). The solver never waits for it.")
        form.addRow("Show each step", self.step_delay)
        layout.addWidget(main)

        self.advanced_button = QToolButton()
        self.advanced_button.setText("Advanced settings")
        self.advanced_button.setCheckable(True)
        self.advanced_button.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
        self.advanced_button.setArrowType(Qt.ArrowType.RightArrow)
        self.advanced_button.setAutoRaise(True)
        inner = QGroupBox()
        adv_form = QFormLayout(inner)
        shown = {f[0] for f in MAIN_FIELDS}
        for f in fields(Config):
            if f.name in shown or f.name in HIDDEN_FIELDS:
                continue
            default = getattr(DEFAULT_CONFIG, f.name)
            adv: QAbstractSpinBox | QCheckBox | QLineEdit = (
                FloatEdit(default) if isinstance(default, float)
                else TextEdit(default) if isinstance(default, str)
                else self._editor(default, None, None, None))
            adv.setObjectName(f.name)
            self.editors[f.name] = adv
            adv_form.addRow(f.name.replace("_", " ").capitalize(), adv)
        # The ~200 advanced settings scroll inside the panel: shown whole, they made the
        # window thousands of pixels tall (the drawings off screen).
        self.advanced_area = QScrollArea()
        self.advanced_area.setWidgetResizable(True)
        self.advanced_area.setFrameShape(QFrame.Shape.NoFrame)
        self.advanced_area.setWidget(inner)
        self.advanced_area.setMinimumHeight(ADVANCED_MIN_HEIGHT)
        self.advanced_area.setVisible(False)

        def toggle(shown: bool) -> None:
            self.advanced_area.setVisible(shown)
            self.advanced_button.setArrowType(Qt.ArrowType.DownArrow if shown
                                              else Qt.ArrowType.RightArrow)

        self.advanced_button.toggled.connect(toggle)
        layout.addWidget(self.advanced_button)
        layout.addWidget(self.advanced_area, 10)

        buttons = QHBoxLayout()
        self.run_button = QPushButton("Run")
        self.run_button.setToolTip("Solve for handles (Ctrl+R)")
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setToolTip("Stop the solve (Esc)")
        self.cancel_button.setEnabled(False)
        self.defaults_button = QPushButton("Defaults")
        self.defaults_button.clicked.connect(self.reset)
        buttons.addWidget(self.run_button)
        buttons.addWidget(self.cancel_button)
        buttons.addWidget(self.defaults_button)
        layout.addLayout(buttons)

        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        self.progress.setTextVisible(True)
        self.progress.setFormat("Idle")
        layout.addWidget(self.progress)
        self.summary = QLabel("")
        self.summary.setWordWrap(True)
        layout.addWidget(self.summary)
        layout.addStretch(1)

    @staticmethod
    def _editor(default: Any, lo: float | None, hi: float | None,
                step: float | None) -> QAbstractSpinBox | QCheckBox:
        if isinstance(default, bool):
            box = QCheckBox()
            box.setChecked(default)
            return box
        if isinstance(default, float):
            spin = QDoubleSpinBox()
            spin.setDecimals(3)
            spin.setRange(float(lo or 0.0), float(hi or 0.0))
            spin.setSingleStep(step or 0.1)
            spin.setValue(default)
            return spin
        spin_i = QSpinBox()
        if default is None:
            # Optional int: the minimum (0) stands for "None" and reads "auto".
            spin_i.setRange(0, INT_RANGE[1])
            spin_i.setSpecialValueText("auto")
            spin_i.setValue(0)
            spin_i.setProperty("optional", True)
            return spin_i
        spin_i.setRange(*(INT_RANGE if lo is None else (int(lo), int(hi or 0))))
        spin_i.setSingleStep(int(step or 1))
        spin_i.setValue(int(default))
        return spin_i

    def values(self) -> dict[str, Any]:
        """The edited fields as a dict (``None`` for an optional field set to "auto")."""
        return self.values_of(list(self.editors))

    def changed_values(self) -> dict[str, Any]:
        """Only the fields that differ from the defaults (what is worth remembering), skipping
        any editor that does not hold a valid value."""
        out: dict[str, Any] = {}
        defaults = DEFAULT_CONFIG.to_dict()
        for name in self.editors:
            try:
                value = self.values_of([name])[name]
            except ValueError:
                continue
            if value != defaults[name]:
                out[name] = value
        return out

    def values_of(self, names: list[str]) -> dict[str, Any]:
        """Values of some editors (``ValueError`` if one holds no valid number)."""
        out: dict[str, Any] = {}
        for name in names:
            editor = self.editors[name]
            if isinstance(editor, QCheckBox):
                out[name] = editor.isChecked()
            elif isinstance(editor, QSpinBox) and editor.property("optional"):
                out[name] = None if editor.value() == editor.minimum() else editor.value()
            else:
                out[name] = editor.value()  # type: ignore[union-attr]
        return out

    def set_values(self, values: dict[str, Any]) -> None:
        """Load editor values (unknown keys and unusable values are ignored)."""
        for name, value in values.items():
            editor = self.editors.get(name)
            if editor is None:
                continue
            try:
                if isinstance(editor, QCheckBox):
                    editor.setChecked(value in (True, "true", "1", 1))
                elif isinstance(editor, QSpinBox):
                    none = value is None or value in ("", "None")
                    editor.setValue(editor.minimum() if none else int(value))
                elif isinstance(editor, TextEdit):
                    editor.setValue(str(value))
                elif isinstance(editor, QDoubleSpinBox | FloatEdit):
                    editor.setValue(float(value))
            except (TypeError, ValueError):
                continue

    def reset(self) -> None:
        """Back to the defaults of :class:`Config`."""
        self.set_values(DEFAULT_CONFIG.to_dict())
        self.step_delay.setValue(DEFAULT_STEP_DELAY_MS)

    def config(self, base: Config = DEFAULT_CONFIG) -> Config:
        """A validated config from the editors (``ValueError`` with the problems if invalid)."""
        return base.replace(**self.values())

    def set_running(self, running: bool) -> None:
        """Enable Cancel while a solve runs."""
        self.cancel_button.setEnabled(running)
