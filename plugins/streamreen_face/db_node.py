"""The base of nodes that read the source database: ``db=`` and ``source=`` properties,
checked before any frame, and the database loaded (or built on demand) in ``start``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from streamreen import MediaError, Node, check_input_file, prop
from streamreen_io import open_input

from .database import check_version, open_database, read_header


@dataclass
class DbProps:
    db: str = prop("", doc="the source database (.srcdb); empty: a cache file named after the source", file="read")
    source: str = prop("", doc="the user's source video; the database is built from it when missing or stale", file="read")


def check_db_props(props: Any) -> None:
    """ValueError when neither a usable db nor a source is given (checked before frames)."""
    if props.source:
        check_input_file(props.source, "source", "a video", missing="source video")
        try:
            open_input(props.source).close()
        except MediaError as exc:
            raise ValueError(f"source video: {exc}") from None
        return
    if not props.db:
        raise ValueError("needs db=FILE (a source database) or source=VIDEO (to build one)")
    check_input_file(props.db, "db", "a source database", missing="source database",
                     hint="; build it with pipelines/source-db.yaml, or give source=VIDEO to build it here")
    try:
        check_version(props.db, read_header(props.db))
    except MediaError as exc:
        raise ValueError(str(exc)) from None


class DatabaseNode(Node):
    """A node that loads (or builds on demand) the source database in ``start``."""

    def check(self) -> None:
        check_db_props(self.props)

    def start(self) -> None:
        self.db = open_database(self.props.db, self.props.source, on_build=lambda text: self.post("info", text))
