"""``sar-gcs put sector|dem|nofly|lkp|wind|fleet FILE``: send an input to a running daemon and wait for its ack."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from gcs.commands.request import add_client_arguments, open_client
from gcs.errors import GcsError
from gcs.service.client import PutItem
from gcs.service.protocol import SINGLE_KINDS

# CLI name -> key kind
KINDS = {"sector": "sectors", "dem": "dem", "nofly": "nofly", "lkp": "lkp", "wind": "wind", "fleet": "fleet"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "put", help="send a sector, DEM tile, no-fly zone, LKP, wind or vehicle registration to the daemon"
    )
    p.add_argument("kind", choices=sorted(KINDS))
    p.add_argument(
        "file",
        nargs="?",
        type=Path,
        help="GeoJSON Feature (FeatureCollection: one put per feature), GeoTIFF (dem), JSON registration (fleet) "
        'or JSON wind ({"speed_m_s": 6, "from_deg": 270})',
    )
    p.add_argument("--id", default=None, help="item id (default: the Feature id, else the file name without suffix)")
    p.add_argument("--delete", metavar="ID", default=None, help="delete item ID instead of putting a file")
    add_client_arguments(p)
    p.set_defaults(run=run)


def _safe_id(text: str) -> str:
    cleaned = re.sub(r"[^A-Za-z0-9_.:-]+", "-", text).strip("-_.:")
    return cleaned[:64] or "item"


def items_from_file(kind: str, path: Path, item_id: str | None) -> list[PutItem]:
    """One :class:`PutItem` per input in ``path`` (a FeatureCollection of sectors or no-fly zones fans out)."""
    data = path.read_bytes()
    if kind in SINGLE_KINDS:
        return [PutItem(kind, kind, data)]
    if kind in ("dem", "fleet"):
        return [PutItem(kind, item_id or _safe_id(path.stem), data)]
    try:
        doc = json.loads(data)
    except ValueError:
        return [PutItem(kind, item_id or _safe_id(path.stem), data)]  # the daemon explains what is wrong
    if isinstance(doc, dict) and doc.get("type") == "FeatureCollection" and isinstance(doc.get("features"), list):
        if item_id is not None:
            raise GcsError("--id cannot name the items of a FeatureCollection")
        out = []
        for i, feature in enumerate(doc["features"]):
            props = feature.get("properties") or {} if isinstance(feature, dict) else {}
            name = (
                (feature.get("id") if isinstance(feature, dict) else None) or props.get("title") or f"{path.stem}-{i}"
            )
            out.append(PutItem(kind, _safe_id(str(name)), json.dumps(feature).encode()))
        return out
    name = item_id or (doc.get("id") if isinstance(doc, dict) and doc.get("id") else None) or path.stem
    return [PutItem(kind, _safe_id(str(name)), data)]


def run(args: argparse.Namespace) -> int:
    kind = KINDS[args.kind]
    if (args.file is None) == (args.delete is None):
        raise GcsError("give either FILE or --delete ID")
    with open_client(args) as client:
        if args.delete is not None:
            ack = client.delete(kind, kind if kind in SINGLE_KINDS else args.delete)
            state = "deleted" if ack.get("deleted") else "was not held"
            print(f"{args.kind} {ack['id']}: {state} (incident revision {ack['revision']})")
            return 0
        acks = client.put_many(items_from_file(kind, args.file, args.id), raise_on_error=False)
    failed = 0
    for ack in acks:
        if ack.get("ok"):
            print(f"{args.kind} {ack['id']}: accepted (incident revision {ack['revision']})")
        else:
            failed += 1
            field = f" (field {ack['field']})" if ack.get("field") else ""
            print(f"{args.kind} {ack['id']}: REFUSED [{ack['code']}] {ack['message']}{field}")
    return 1 if failed else 0
