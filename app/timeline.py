"""The timeline: a scrubber for ``t`` from the reference pose to the target pose.

A slider with tick marks at the in-betweens export writes (``t = i / (K + 1)``), the time,
play / pause / loop at a frame rate (stepping through those frames, as the export plays), the
easing, the target (solved or posed) and onion skin.
"""

from __future__ import annotations

from PySide6.QtCore import QRect, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QPainter, QPaintEvent, QPen
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QHBoxLayout,
    QLabel,
    QSlider,
    QSpinBox,
    QStyle,
    QStyleOptionSlider,
    QToolButton,
    QWidget,
)

from toonrig.core.config import DEFAULT_CONFIG
from toonrig.core.interpolate import EASINGS, frame_times

#: Slider steps over t in [0, 1].
SLIDER_STEPS = 1000
#: Frame-rate range and default of playback (frames per second).
FPS_RANGE, DEFAULT_FPS = (1.0, 60.0), 12.0
#: Default and maximum number of in-betweens (the CLI's --max-inbetweens default).
DEFAULT_INBETWEENS, MAX_INBETWEENS = 8, DEFAULT_CONFIG.max_inbetweens


class TickSlider(QSlider):
    """A horizontal slider that draws a tick at each time in :attr:`ticks` (``[0, span]``),
    a long one at every key (the ends; every whole ``t`` over many keys)."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(Qt.Orientation.Horizontal, parent)
        self.ticks: list[float] = []
        self.span = 1.0
        self.setRange(0, SLIDER_STEPS)
        self.setMinimumHeight(28)

    def set_ticks(self, ticks: list[float]) -> None:
        self.ticks = list(ticks)
        self.update()

    def _groove_and_handle(self) -> tuple[QRect, QRect]:
        """The slider's groove and handle rectangles, as the style draws them."""
        option = QStyleOptionSlider()
        self.initStyleOption(option)
        control = QStyle.ComplexControl.CC_Slider
        return (self.style().subControlRect(control, option, QStyle.SubControl.SC_SliderGroove,
                                            self),
                self.style().subControlRect(control, option, QStyle.SubControl.SC_SliderHandle,
                                            self))

    def value_at(self, x: float) -> int:
        """The slider value under widget x-coordinate ``x`` (the handle's centre there)."""
        groove, handle = self._groove_and_handle()
        span = max(groove.width() - handle.width(), 1)
        pos = int(round(x - groove.x() - handle.width() / 2.0))
        return QStyle.sliderValueFromPosition(self.minimum(), self.maximum(),
                                              min(max(pos, 0), span), span)

    def mousePressEvent(self, event) -> None:  # noqa: N802 (Qt API)
        # A click on the track jumps there (as animation apps do), then drags from there;
        # Qt's default only steps a page towards the click.
        if event.button() == Qt.MouseButton.LeftButton:
            _, handle = self._groove_and_handle()
            if not handle.contains(event.position().toPoint()):
                self.setValue(self.value_at(event.position().x()))
        super().mousePressEvent(event)

    def paintEvent(self, event: QPaintEvent) -> None:  # noqa: N802 (Qt API)
        super().paintEvent(event)
        if not self.ticks:
            return
        groove, handle = self._groove_and_handle()
        span = groove.width() - handle.width()
        x0 = groove.x() + handle.width() / 2.0
        painter = QPainter(self)
        painter.setPen(QPen(QColor("#6a6a6a"), 1.0))
        bottom = self.height() - 1
        for i, t in enumerate(self.ticks):
            x = round(x0 + t / self.span * span)
            key = i in (0, len(self.ticks) - 1) or abs(t - round(t)) < 1e-9
            painter.setPen(QPen(QColor("#2b6cb0" if key and self.span > 1 else "#6a6a6a"),
                                2.0 if key and self.span > 1 else 1.0))
            painter.drawLine(x, bottom - (9 if key and self.span > 1 else 7 if key else 4),
                             x, bottom)
        painter.end()


class Timeline(QWidget):
    """Scrubber and playback controls.

    Signals
    -------
    time_changed(float)
        The time ``t`` in [0, 1].
    easing_changed(str), target_changed(bool), onion_changed(bool), inbetweens_changed(int)
    """

    time_changed = Signal(float)
    #: Over many keys: the loop toggle (the last key back to the reference) changed.
    loop_changed = Signal(bool)
    easing_changed = Signal(str)
    target_changed = Signal(bool)
    onion_changed = Signal(bool)
    inbetweens_changed = Signal(int)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.t = 1.0
        #: Keys on the timeline (2: t in [0, 1]; N: t in [0, N - 1], or [0, N] with Loop).
        self.n_keys = 2
        self.play_button = QToolButton()
        self.play_button.setCheckable(True)
        self.play_button.setToolTip("Play / pause (Space)")
        self.play_button.setIcon(self.style().standardIcon(QStyle.StandardPixmap.SP_MediaPlay))
        self.slider = TickSlider()
        self.slider.setToolTip("Time from the reference pose (left) to the target pose (right)")
        self.time_label = QLabel()
        self.time_label.setMinimumWidth(150)
        self.loop = QCheckBox("Loop")
        self.fps = QDoubleSpinBox()
        self.fps.setRange(*FPS_RANGE)
        self.fps.setValue(DEFAULT_FPS)
        self.fps.setSuffix(" fps")
        self.fps.setDecimals(1)
        self.inbetweens = QSpinBox()
        self.inbetweens.setRange(0, MAX_INBETWEENS)
        self.inbetweens.setValue(DEFAULT_INBETWEENS)
        self.inbetweens.setToolTip("In-betweens that export writes (the ticks on the timeline)")
        self.easing = QComboBox()
        self.easing.addItems(list(EASINGS))
        self.target = QComboBox()
        self.target.addItems(["solved", "posed"])
        self.target.setToolTip("Animate to the solved deformed pose or to the pose you made")
        self.onion = QCheckBox("Onion skin")
        self.onion.setToolTip("Show the reference and target keys faintly")
        lay = QHBoxLayout(self)
        lay.setContentsMargins(6, 2, 6, 2)
        lay.addWidget(self.play_button)
        lay.addWidget(self.slider, 1)
        lay.addWidget(self.time_label)
        for label, widget in (("", self.loop), ("", self.fps), ("In-betweens", self.inbetweens),
                              ("Easing", self.easing), ("Target", self.target),
                              ("", self.onion)):
            if label:
                lay.addWidget(QLabel(label))
            lay.addWidget(widget)
        self.timer = QTimer(self)
        self.timer.timeout.connect(self.step)
        self.play_button.toggled.connect(self.set_playing)
        self.slider.valueChanged.connect(self._slid)
        self.fps.valueChanged.connect(self._fps_changed)
        self.inbetweens.valueChanged.connect(self._inbetweens_changed)
        self.easing.currentTextChanged.connect(self.easing_changed.emit)
        self.target.currentIndexChanged.connect(lambda i: self.target_changed.emit(i == 1))
        self.onion.toggled.connect(self.onion_changed.emit)
        self.loop.toggled.connect(self._loop_toggled)
        self._inbetweens_changed(self.inbetweens.value())
        self.set_time(1.0, emit=False)

    # --- time ----------------------------------------------------------------------------------

    @property
    def span(self) -> float:
        """The last time: 1 for two keys, ``N - 1`` over N keys (``N`` when looping)."""
        if self.n_keys <= 2:
            return 1.0
        return float(self.n_keys if self.loop.isChecked() else self.n_keys - 1)

    def set_keys(self, n_keys: int) -> None:
        """Run over ``n_keys`` keys (a rig over many keys; 2 gives the two-key timeline)."""
        self.n_keys = max(int(n_keys), 2)
        self.time_label.setMinimumWidth(270 if self.n_keys > 2 else 150)  # no jumping slider
        self._span_changed()

    def _span_changed(self) -> None:
        span = self.span
        self.slider.span = span
        self.slider.blockSignals(True)
        self.slider.setRange(0, round(SLIDER_STEPS * span))
        self.slider.blockSignals(False)
        self.slider.set_ticks(self.frames())
        self.set_time(self.t, emit=False)

    def _loop_toggled(self, loop: bool) -> None:
        if self.n_keys > 2:
            self._span_changed()
            self.loop_changed.emit(loop)

    def frames(self) -> list[float]:
        """The export's frame times ``i / (K + 1)``, keys included; over many keys, every
        segment's (``k + i / (K + 1)``), the last key included unless looping."""
        k = self.inbetweens.value()
        if self.n_keys <= 2:
            return frame_times(k).tolist()
        segments = int(round(self.span))
        out = [s + i / (k + 1) for s in range(segments) for i in range(k + 1)]
        return out if self.loop.isChecked() else [*out, float(segments)]

    def set_time(self, t: float, emit: bool = True) -> None:
        """Move the scrubber to ``t`` exactly (the slider shows it rounded)."""
        self.t = min(max(float(t), 0.0), self.span)
        self.slider.blockSignals(True)
        self.slider.setValue(round(self.t * SLIDER_STEPS))
        self.slider.blockSignals(False)
        frames = self.frames()
        index = next((i for i, f in enumerate(frames) if abs(f - self.t) < 1e-9), None)
        where = f"frame {index}/{len(frames) - 1}" if index is not None else "between frames"
        if self.n_keys > 2:
            key = round(self.t)
            if abs(self.t - key) < 1e-9:
                where = f"key {key % self.n_keys} · {where}"
            else:
                k = int(self.t)
                where = f"key {k} → {(k + 1) % self.n_keys} · {where}"
        self.time_label.setText(f"t = {self.t:.3f} · {where}")
        if emit:
            self.time_changed.emit(self.t)

    def _slid(self, value: int) -> None:
        self.set_time(value / SLIDER_STEPS)

    def set_target_posed(self, posed: bool, emit: bool = False) -> None:
        self.target.blockSignals(not emit)
        self.target.setCurrentIndex(1 if posed else 0)
        self.target.blockSignals(False)

    def set_target_posed_emit(self, posed: bool) -> None:
        self.set_target_posed(posed, emit=True)

    @property
    def target_posed(self) -> bool:
        return self.target.currentIndex() == 1

    # --- playback ------------------------------------------------------------------------------

    @property
    def playing(self) -> bool:
        return self.timer.isActive()

    def set_playing(self, play: bool) -> None:
        """Start or pause playback at the chosen frame rate."""
        if play and not self.playing:
            if self.t >= self.span and not self.loop.isChecked():
                self.set_time(0.0)
            self.timer.start(round(1000.0 / self.fps.value()))
        elif not play:
            self.timer.stop()
        icon = QStyle.StandardPixmap.SP_MediaPause if play else QStyle.StandardPixmap.SP_MediaPlay
        self.play_button.setIcon(self.style().standardIcon(icon))
        self.play_button.blockSignals(True)
        self.play_button.setChecked(play)
        self.play_button.blockSignals(False)

    def step(self) -> None:
        """Advance to the next export frame (wrapping if looping, else stopping at the end)."""
        frames = self.frames()
        later = [f for f in frames if f > self.t + 1e-9]
        if later:
            self.set_time(later[0])
        elif self.loop.isChecked():
            self.set_time(0.0)
        else:
            self.set_playing(False)
            return
        if not later[1:] and not self.loop.isChecked() and later:
            self.set_playing(False)

    def _fps_changed(self, fps: float) -> None:
        if self.playing:
            self.timer.setInterval(round(1000.0 / fps))

    def _inbetweens_changed(self, k: int) -> None:
        self.slider.set_ticks(self.frames())
        self.set_time(self.t, emit=False)
        self.inbetweens_changed.emit(k)

    def tick_positions(self) -> list[int]:
        """Slider values of the ticks (for tests)."""
        return [round(t * SLIDER_STEPS) for t in self.slider.ticks]

    def key_tick_times(self) -> list[float]:
        """The times of the long (key) ticks (for tests)."""
        return [t for i, t in enumerate(self.slider.ticks)
                if i in (0, len(self.slider.ticks) - 1) or abs(t - round(t)) < 1e-9]

    def groove_rect(self) -> QRect:
        return self.slider._groove_and_handle()[0]
