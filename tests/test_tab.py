"""app/tab.py: the typed panel registry; ``Session`` is a ``Tab`` (mypy checks it structurally)."""

from __future__ import annotations

from app.tab import CLASSROOM, LESSONS, PanelKey, PanelRegistry


class Link:
    def following(self) -> bool:
        return True

    def lessons_changed(self) -> None:
        pass


def test_panels_are_found_by_their_key_and_folders_by_name() -> None:
    reg = PanelRegistry()
    assert reg.get(CLASSROOM) is None and reg.get(LESSONS) is None
    link = Link()
    reg.add(CLASSROOM, link)
    assert reg.get(CLASSROOM) is link and reg.get(LESSONS) is None
    other: PanelKey[Link] = PanelKey("classroom")  # the same name is another key
    assert reg.get(other) is None
    folder = object()
    reg.add_folder("state", folder)
    assert reg.folders == {"state": folder}
