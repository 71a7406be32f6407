"""What one part of the app sees of a browser tab: ``Tab``, the session's public API as the panels,
the scene's owner, the exports and the classroom code use it, and ``PanelRegistry``, where a tab's
panels are found by typed key.

``app.session.Session`` implements ``Tab``; the modules that use a tab import this module, not
``app.session``, so the session can build them without an import cycle. Invalid input to any
setter raises ``ValueError`` (the previous state is kept).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar

if TYPE_CHECKING:
    import viser

    from app.config import ServerConfig
    from app.sim_history import SimHistory
    from app.snapshot import Snapshot
    from lessons import Lesson
    from rpr_core import RPRParams
    from rpr_core.arm import Arm
    from rpr_core.lab_state import Camera, LabState

__all__ = ["CLASSROOM", "LESSONS", "ClassroomLink", "LabHost", "LessonsLink", "PanelKey",
           "PanelRegistry", "Renderer", "Tab"]

# ``renderer(snapshot, pushed)``: one display update (``Session.on_render``).
Renderer = Callable[["Snapshot", frozenset[str]], None]

T = TypeVar("T")


@dataclass(frozen=True, eq=False)
class PanelKey(Generic[T]):
    """The key of one kind of panel; ``PanelRegistry.get(key)`` is a ``T`` or None."""

    name: str


class PanelRegistry:
    """A tab's panels: their folders by name (shown or hidden together) and the panel objects
    other parts of the app talk to, by typed key."""

    def __init__(self) -> None:
        self.folders: dict[str, Any] = {}  # panel name -> viser folder handle
        self._panels: dict[PanelKey[Any], Any] = {}

    def add_folder(self, name: str, folder: Any) -> None:
        self.folders[name] = folder

    def add(self, key: PanelKey[T], panel: T) -> None:
        self._panels[key] = panel

    def get(self, key: PanelKey[T]) -> T | None:
        panel: T | None = self._panels.get(key)
        return panel


class LessonsLink(Protocol):
    """What the classroom hub uses of a tab's Lessons panel (app.panels.lessons)."""

    lessons: list[Lesson]

    def position(self) -> tuple[Lesson | None, int]:
        """(open lesson or None, step index), read together."""
        ...

    def standing(self) -> tuple[Lesson | None, int, dict[str, set[int]], str]:
        """(open lesson, step index, solved steps per lesson name, nickname or "")."""
        ...

    def open(self, lesson: Lesson, index: int | None = ..., *, apply: bool = ...) -> None: ...

    def close_lesson(self) -> None: ...


class ClassroomLink(Protocol):
    """What the Lessons panel uses of its tab's Classroom panel (app.panels.classroom)."""

    def following(self) -> bool:
        """True while the lecturer drives this tab's view."""
        ...

    def lessons_changed(self) -> None:
        """A lesson step was opened or solved here: the lecturers' counts change."""
        ...


LESSONS: PanelKey[LessonsLink] = PanelKey("lessons")
CLASSROOM: PanelKey[ClassroomLink] = PanelKey("classroom")


class LabHost(Protocol):
    """What a tab uses of its server (``app.server.LabServer``)."""

    viser: viser.ViserServer | None

    @property
    def config(self) -> ServerConfig: ...

    @property
    def port(self) -> int: ...

    @property
    def url(self) -> str: ...

    @property
    def sessions(self) -> Sequence[Tab]: ...


class Tab(Protocol):
    """One browser tab's lab (``app.session.Session``; its module docstring)."""

    client: viser.ClientHandle
    server: LabHost
    registry: PanelRegistry
    scene: Any  # app.scene.ArmScene once built
    history_provider: Callable[[], SimHistory | None] | None

    @property
    def history(self) -> SimHistory: ...

    @property
    def last_snapshot(self) -> Snapshot | None: ...

    @property
    def client_id(self) -> int: ...

    @property
    def ready(self) -> bool: ...

    @property
    def state(self) -> LabState: ...

    @property
    def simulating(self) -> bool: ...

    @property
    def simulation_spec(self) -> dict[str, Any]: ...

    @property
    def simulation_time(self) -> float: ...

    def on_render(self, renderer: Renderer, *, scene: bool = False) -> None: ...

    def register_panel(self, name: str, folder: Any) -> None: ...

    def add_listener(self, callback: Callable[[Any], None]) -> Callable[[], None]: ...

    def set_state(self, *, q: Any = None, qd: Any = None, qdd: Any = None,
                  _from_widget: bool = False) -> LabState: ...

    def set_component(self, name: str, index: int, value: float, *,
                      _from_widget: bool = False) -> LabState: ...

    def set_params(self, params: RPRParams, *, _from_widget: bool = False) -> LabState: ...

    def update_params(self, *, _from_widget: bool = False, **changes: Any) -> LabState: ...

    def set_arm(self, arm: Arm, *, keep_state: bool = False) -> LabState: ...

    def set_view(self, _from_widget: bool = False, **options: Any) -> LabState: ...

    def apply(self, lab_state: LabState) -> None: ...

    def hold(self, *, wait: bool = True) -> AbstractContextManager[bool]: ...

    def camera(self) -> Camera | None: ...

    def show_panels(self, names: Iterable[str] | None) -> None: ...

    def notify(self, title: str, body: str, *, color: Any = None,
               auto_close_seconds: float | None = 6.0) -> None: ...

    def refresh(self) -> None: ...

    def start_simulation(self, spec: dict[str, Any] | None = None) -> None: ...

    def set_torque(self, spec: dict[str, Any]) -> None: ...

    def pause_simulation(self) -> None: ...

    def resume_simulation(self) -> None: ...

    def step_simulation(self, frames: int = 1) -> None: ...

    def reset_simulation(self) -> None: ...

    def set_speed(self, speed: float) -> None: ...

    def shown_history(self) -> SimHistory: ...
