"""``reparto schema``: the JSON Schema of the mission format (``--scene``: of scene files)."""

from __future__ import annotations

import json

from ..registry import installed
from ..schema import mission_schema, scene_schema


def add_parser(sub) -> None:
    p = sub.add_parser(
        "schema",
        help="print the JSON Schema of missions (for editors / yaml-language-server)",
        description="The JSON Schema of the mission format with the installed skills and "
        "their parameters, for editors (yaml-language-server); docs/mission.schema.json "
        "is its committed copy. --scene: the schema of scene files.",
    )
    p.add_argument("-o", "--output", help="write to a file instead of stdout")
    p.add_argument("--batch", action="store_true", help="the schema of batch files ('reparto batch') instead")
    p.add_argument("--scene", action="store_true", help="the schema of scene files instead of missions")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.batch:
        from ..batch.spec import batch_schema

        text = json.dumps(batch_schema(), indent=2)
    else:
        text = json.dumps(scene_schema() if args.scene else mission_schema(installed()), indent=2)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    else:
        print(text)
    return 0
