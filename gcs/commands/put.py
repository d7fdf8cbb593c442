"""``sar-gcs put sector(s)|dem|nofly|lkp|wind|fleet|track(s)|clue(s) FILE``: send an input to a running daemon, wait
for its ack.

``put sectors`` takes a CalTopo/SARTopo export as it is (:mod:`gcs.inputs.caltopo`): a FeatureCollection's polygon
Assignments become sectors, an LKP marker the LKP, no-fly markers and polygons no-fly zones; what is none of these
is listed as skipped. ``put tracks`` also takes a GPX file (one ``<trk>``; the id: ``--id``, else the file name).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gcs.commands.request import add_client_arguments, open_client
from gcs.config.load import load_config
from gcs.config.service import CaltopoConfig
from gcs.errors import GcsError
from gcs.inputs.caltopo import Skipped, safe_id, split_export
from gcs.service.client import PutItem
from gcs.service.protocol import SINGLE_KINDS
from gcs.service.tracks import is_gpx

# CLI name -> key kind
KINDS = {
    "sector": "sectors",
    "sectors": "sectors",
    "dem": "dem",
    "nofly": "nofly",
    "lkp": "lkp",
    "wind": "wind",
    "fleet": "fleet",
    "tracks": "tracks",
    "track": "tracks",
    "clues": "clues",
    "clue": "clues",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "put", help="send a sector, DEM tile, no-fly zone, LKP, wind, vehicle registration, track or clue to the daemon"
    )
    p.add_argument("kind", choices=sorted(KINDS))
    p.add_argument(
        "file",
        nargs="?",
        type=Path,
        help="GeoJSON Feature (FeatureCollection: one put per feature; for sectors a CalTopo/SARTopo export as it "
        'is), GeoTIFF (dem), JSON registration (fleet), JSON wind ({"speed_m_s": 6, "from_deg": 270}) or GPX '
        "(tracks)",
    )
    p.add_argument("--id", default=None, help="item id (default: the Feature id, else the file name without suffix)")
    p.add_argument("--delete", metavar="ID", default=None, help="delete item ID instead of putting a file")
    add_client_arguments(p)
    p.set_defaults(run=run)


def items_from_file(
    kind: str, path: Path, item_id: str | None, caltopo: CaltopoConfig | None = None
) -> tuple[list[PutItem], tuple[Skipped, ...]]:
    """One :class:`PutItem` per input in ``path`` (a FeatureCollection of sectors or no-fly zones fans out; with
    ``caltopo``, a sectors FeatureCollection is split as a CalTopo export), and the features skipped."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise GcsError(f"cannot read {path}: {err.strerror or err}") from None
    if kind in SINGLE_KINDS:
        return [PutItem(kind, kind, data)], ()
    if kind in ("dem", "fleet") or (kind == "tracks" and is_gpx(data)):
        return [PutItem(kind, item_id or safe_id(path.stem), data)], ()
    try:
        doc = json.loads(data)
    except ValueError:
        return [PutItem(kind, item_id or safe_id(path.stem), data)], ()  # the daemon explains what is wrong
    if isinstance(doc, dict) and doc.get("type") == "FeatureCollection" and isinstance(doc.get("features"), list):
        if item_id is not None:
            raise GcsError("--id cannot name the items of a FeatureCollection")
        if kind == "sectors" and caltopo is not None:
            split = split_export(doc, caltopo, path.stem)
            items = [PutItem(i.kind, i.item_id, json.dumps(i.feature).encode()) for i in split.items]
            return items, split.skipped
        out = []
        for i, feature in enumerate(doc["features"]):
            props = feature.get("properties") or {} if isinstance(feature, dict) else {}
            name = (
                (feature.get("id") if isinstance(feature, dict) else None) or props.get("title") or f"{path.stem}-{i}"
            )
            out.append(PutItem(kind, safe_id(str(name)), json.dumps(feature).encode()))
        return out, ()
    name = item_id or (doc.get("id") if isinstance(doc, dict) and doc.get("id") else None) or path.stem
    return [PutItem(kind, safe_id(str(name)), data)], ()


def run(args: argparse.Namespace) -> int:
    kind = KINDS[args.kind]
    if (args.file is None) == (args.delete is None):
        raise GcsError("give either FILE or --delete ID")
    if args.delete is not None:
        with open_client(args) as client:
            ack = client.delete(kind, kind if kind in SINGLE_KINDS else args.delete)
        state = "deleted" if ack.get("deleted") else "was not held"
        print(f"{args.kind} {ack['id']}: {state} (incident revision {ack['revision']})")
        return 0
    items, skipped = items_from_file(kind, args.file, args.id, load_config(*args.config).service.caltopo)
    for s in skipped:
        print(f"skipped {s.describe()}")
    others = sorted({i.kind for i in items} - {kind})
    if others:
        print(f"this file also puts: {', '.join(others)}")
    if not items:
        print(f"{args.file}: nothing to put")
        return 1
    with open_client(args) as client:
        acks = client.put_many(items, raise_on_error=False)
    failed = 0
    for item, ack in zip(items, acks, strict=True):
        label = args.kind if item.kind == kind else item.kind
        if ack.get("ok"):
            print(f"{label} {ack['id']}: accepted (incident revision {ack['revision']})")
        else:
            failed += 1
            field = f" (field {ack['field']})" if ack.get("field") else ""
            print(f"{label} {ack['id']}: REFUSED [{ack['code']}] {ack['message']}{field}")
    return 1 if failed else 0
