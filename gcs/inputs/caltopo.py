"""A CalTopo/SARTopo GeoJSON export, split into the daemon's inputs (``sar-gcs put sectors FILE``).

An export is a FeatureCollection whose features carry ``properties.class`` (``Assignment``, ``Marker``,
``Shape``, ``Folder``, ...). :func:`split_export` maps each feature by the rules of ``docs/api.md``
("CalTopo and SARTopo exports"): polygon Assignments (and features without a ``class``, this project's own) are
sectors; a point titled with an ``lkp_words`` word is the LKP; a point or polygon titled with a ``nofly_words``
word is a no-fly zone; everything else is skipped and listed. Sectors that name no entry or exit get the ones
:func:`gcs.service.intake.derived_entry_exit` picks toward the export's LKP. Nothing is sent by this module.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from gcs.config.service import CaltopoConfig
from gcs.errors import GcsError
from gcs.service.intake import derived_entry_exit, lonlat, polygon_of
from gcs.service.protocol import ServiceError


@dataclass(frozen=True, slots=True)
class ExportItem:
    """One input to put: its key kind (``sectors``, ``lkp`` or ``nofly``), item id and Feature."""

    kind: str
    item_id: str
    feature: dict[str, Any]
    source: str  # "features[i] (Class 'title')", for messages


@dataclass(frozen=True, slots=True)
class Skipped:
    """A feature that is not an input, and why."""

    index: int
    feature_class: str
    title: str
    reason: str

    def describe(self) -> str:
        return f"features[{self.index}] ({self.feature_class} {self.title!r}): {self.reason}"


@dataclass(frozen=True, slots=True)
class ExportSplit:
    items: tuple[ExportItem, ...]
    skipped: tuple[Skipped, ...]


def safe_id(text: str) -> str:
    """``text`` as an item id: runs of characters other than letters, digits, ``_ . : -`` become ``-``."""
    cleaned = re.sub(r"[^A-Za-z0-9_.:-]+", "-", text).strip("-_.:")
    return cleaned[:64] or "item"


def titled(title: str, words: tuple[str, ...]) -> bool:
    """Whether ``title`` holds one of ``words`` as a whole word (case-insensitive)."""
    return any(re.search(rf"(?<![A-Za-z0-9]){re.escape(w)}(?![A-Za-z0-9])", title, re.IGNORECASE) for w in words)


def _first(*values: Any) -> str | None:
    for v in values:
        if v is not None and not isinstance(v, bool) and str(v).strip():
            return str(v).strip()
    return None


def _properties(feature: dict[str, Any]) -> dict[str, Any]:
    props = feature.get("properties")
    return props if isinstance(props, dict) else {}


def _geometry_type(feature: dict[str, Any]) -> str | None:
    geometry = feature.get("geometry")
    kind = geometry.get("type") if isinstance(geometry, dict) else None
    return kind if isinstance(kind, str) else None


def _classify(index: int, feature: Any, rules: CaltopoConfig, stem: str) -> ExportItem | Skipped:
    if not isinstance(feature, dict) or feature.get("type") != "Feature":
        return Skipped(index, "-", "", "not a GeoJSON Feature")
    props = _properties(feature)
    cls = props.get("class")
    title = _first(props.get("title")) or ""
    geometry = _geometry_type(feature)
    source = f"features[{index}] ({cls or 'Feature'} {title!r})"
    if cls is None:  # this project's own sector features, as before: the daemon judges them
        name = _first(feature.get("id"), title) or f"{stem}-{index}"
        return ExportItem("sectors", safe_id(name), feature, source)
    cls = str(cls)
    if cls == "Assignment":
        if geometry in ("LineString", "MultiLineString"):  # CalTopo's line assignments; other shapes: the daemon says
            return Skipped(index, cls, title, f"a {geometry} assignment has no area to plan around (not a sector)")
        name = _first(props.get("number"), props.get("letter"), feature.get("id"), title) or f"{stem}-{index}"
        return ExportItem("sectors", safe_id(name), feature, source)
    if geometry == "Point" and titled(title, rules.lkp_words):
        point = {"type": "Feature", "geometry": feature["geometry"], "properties": {}}
        return ExportItem("lkp", "lkp", point, source)
    if geometry in ("Point", "Polygon") and titled(title, rules.nofly_words):
        zone_props = {"radius_m": props.get("radius_m", rules.nofly_marker_radius_m)} if geometry == "Point" else {}
        zone = {"type": "Feature", "geometry": feature["geometry"], "properties": zone_props}
        return ExportItem("nofly", safe_id(_first(title, feature.get("id")) or f"{stem}-{index}"), zone, source)
    return Skipped(index, cls, title, "not a polygon Assignment, an LKP point or a no-fly zone")


def _with_entry_exit(item: ExportItem, lkp: tuple[float, float]) -> ExportItem:
    """``item`` with the entry nearest ``lkp`` and the exit farthest from it, unless it names either."""
    props = _properties(item.feature)
    if "entry" in props or "exit" in props:
        return item
    try:
        ring = polygon_of(item.feature["geometry"], "sector")
    except ServiceError:
        return item  # the daemon refuses it with its field
    entry, exit_ = derived_entry_exit(ring, lkp)
    feature = {**item.feature, "properties": {**props, "entry": list(entry), "exit": list(exit_)}}
    return ExportItem(item.kind, item.item_id, feature, item.source)


def split_export(doc: dict[str, Any], rules: CaltopoConfig, stem: str) -> ExportSplit:
    """The inputs of the FeatureCollection ``doc`` (``stem``: the file name, for features without a name).

    Raises :class:`GcsError` (before anything is sent) when two features would put the same item id."""
    items: list[ExportItem] = []
    skipped: list[Skipped] = []
    for index, feature in enumerate(doc.get("features") or []):
        out = _classify(index, feature, rules, stem)
        if isinstance(out, Skipped):
            skipped.append(out)
        elif out.kind == "lkp" and any(i.kind == "lkp" for i in items):
            cls = str(feature["properties"].get("class"))
            skipped.append(
                Skipped(index, cls, str(feature["properties"].get("title")), "a second LKP (the first wins)")
            )
        else:
            items.append(out)
    seen: dict[tuple[str, str], ExportItem] = {}
    for item in items:
        earlier = seen.setdefault((item.kind, item.item_id), item)
        if earlier is not item:
            raise GcsError(f"{earlier.source} and {item.source} would both put {item.kind} {item.item_id!r}")
    lkp_item = next((i for i in items if i.kind == "lkp"), None)
    if lkp_item is not None:
        try:
            at = lonlat(lkp_item.feature["geometry"].get("coordinates"), "geometry.coordinates")
        except ServiceError:
            at = None
        if at is not None:
            items = [_with_entry_exit(i, at) if i.kind == "sectors" else i for i in items]
    return ExportSplit(tuple(items), tuple(skipped))
