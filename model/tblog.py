"""Reading the scalars back from a run's TensorBoard event files (tensorboardX writes them; this
needs neither TensorFlow nor TensorBoard)."""

import struct
from pathlib import Path

from shapes import InputError


def read_scalars(folder) -> dict[str, list[tuple[int, float]]]:
    """{tag: [(step, value), ...]} from every event file in `folder`, in step order."""
    from tensorboardX.proto.event_pb2 import Event

    files = sorted(Path(folder).glob("events.out.tfevents.*"))
    if not files:
        raise InputError(f"no TensorBoard event files in {folder}")
    scalars: dict[str, list[tuple[int, float]]] = {}
    for path in files:
        for record in _records(path):
            event = Event.FromString(record)
            for value in event.summary.value:
                if value.HasField("simple_value"):
                    scalars.setdefault(value.tag, []).append((event.step, value.simple_value))
    return {tag: sorted(points) for tag, points in scalars.items()}


def _records(path: Path):
    """The payloads of a TFRecord file: length (8 bytes), its CRC (4), data, data's CRC (4). A
    truncated last record (a run still writing) ends the file."""
    with open(path, "rb") as file:
        while header := file.read(12):
            if len(header) < 12:
                return
            (length,) = struct.unpack("<Q", header[:8])
            data = file.read(length + 4)
            if len(data) < length + 4:
                return
            yield data[:length]
