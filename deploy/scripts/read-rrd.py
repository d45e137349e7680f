"""Reads a Rerun recording back with the Rerun SDK and prints what it holds as JSON: every entity path, and
each scalar series by entity as {step: value}. The end-to-end test of `swarm run --save` checks these against
the run's own logs. Usage: PYTHONPATH=$(bash deploy/scripts/setup-rerun.sh) python3 read-rrd.py FILE.rrd"""

import json
import sys

import pyarrow as pa
import rerun as rr
from rerun.experimental import RrdReader


def main(path: str) -> None:
    entities: set[str] = set()
    series: dict[str, dict[int, float]] = {}
    static: set[str] = set()
    for chunk in RrdReader(path).stream():
        entities.add(chunk.entity_path)
        if chunk.is_static:
            static.add(chunk.entity_path)
        if not chunk.entity_path.startswith("/metrics/"):
            continue
        batch: pa.RecordBatch = chunk.to_record_batch()
        steps = batch.column(batch.schema.get_field_index("step")).to_pylist()
        scalar = [i for i, f in enumerate(batch.schema) if f.name.endswith("scalars")]
        if not scalar:
            continue
        values = batch.column(scalar[0]).to_pylist()
        out = series.setdefault(chunk.entity_path, {})
        for step, value in zip(steps, values):
            if value:
                out[int(step)] = float(value[0])
    print(json.dumps({
        "rerun_version": rr.__version__,
        "entities": sorted(entities),
        "static": sorted(static),
        "series": {e: {str(k): v for k, v in sorted(s.items())} for e, s in series.items()},
    }))


if __name__ == "__main__":
    main(sys.argv[1])
