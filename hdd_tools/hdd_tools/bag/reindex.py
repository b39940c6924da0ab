"""``ros2 bag reindex <bag>``: make a recorder-killed bag readable by every MCAP/rosbag2 reader again.

A recorder killed by SIGKILL (or a power cut) leaves ``<bag>/<name>_0.mcap`` without its summary, footer and
closing magic, and no ``metadata.yaml``. Our reader (:func:`hdd_tools.bag.open_bag`) already reads such a file
up to its last complete chunk; rosbags and mcap's indexed readers do not. Reindexing reads every complete chunk
(at most the chunk in progress at the kill is lost: ``DEFAULT_CHUNK_SIZE`` = 768 KiB, ~1,500 RISE-NN samples)
and writes the file again, finalised: same schemas, channels (QoS, type hash), messages with their log and
publish times, MCAP metadata records (``run_info``), then summary, footer and ``metadata.yaml``. The rewrite
goes to a temporary file first and replaces the original only when complete, so a failure leaves the bag as it
was. rosbag2's own reindex only rewrites metadata.yaml: with MCAP that is not enough for a file without summary.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from .errors import BagError
from .reader import open_bag
from .writer import BagWriter


@dataclass
class ReindexResult:
    bag_dir: Path
    mcap: Path
    messages: int
    topics: int
    was_truncated: bool


def reindex(bag: str | os.PathLike[str]) -> ReindexResult:
    """Rewrite the bag's .mcap finalised from its complete chunks and write metadata.yaml; return what was kept."""
    path = Path(bag)
    bag_dir = path if path.is_dir() else path.parent
    src = open_bag(path if path.is_file() else bag_dir)
    if len(src.files) != 1:
        raise BagError(f"reindex handles one-file bags; {bag_dir} has {len(src.files)} .mcap files")
    mcap = src.files[0]
    with tempfile.TemporaryDirectory(prefix=".reindex-", dir=bag_dir.parent) as tmp:
        writer = BagWriter(Path(tmp) / bag_dir.name)
        writer.file_name = mcap.name  # metadata.yaml names the file as it is in the bag directory
        try:
            for name, rec in src.metadata_records.items():
                if name != "rosbag2":  # the final record is rewritten by close()
                    writer.add_metadata(name, rec)
            custom = dict(src.custom_data) or dict(src.metadata_records.get("run_info", {}))
            for key, value in custom.items():
                writer.set_custom_data(key, value)
            for info in src.topics.values():
                writer.add_topic(info.name, info.type, info.offered_qos_profiles, info.type_hash,
                                 info.schema_text or None)
            for msg in src.messages():
                writer.write(msg.topic, msg.data, msg.log_time, msg.publish_time)
        finally:
            writer.close()
        os.replace(writer.mcap_path, mcap)  # same file system: atomic
        shutil.copyfile(writer.bag_dir / "metadata.yaml", bag_dir / "metadata.yaml.tmp")
        os.replace(bag_dir / "metadata.yaml.tmp", bag_dir / "metadata.yaml")
    kept = sum(i.count for i in src.topics.values())
    return ReindexResult(bag_dir, mcap, kept, len(src.topics), src.truncated)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ros2 bag reindex",
                                     description="Reconstruct metadata file for a bag (and finalise a cut MCAP)")
    parser.add_argument("bag_path", help="Bag to reindex")
    parser.add_argument("storage_id", nargs="?", default="mcap", choices=["mcap"], help="storage (mcap)")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        result = reindex(args.bag_path)
    except (BagError, OSError) as exc:
        print(f"ros2 bag reindex: {exc}", file=sys.stderr)
        return 1
    state = "was cut short; kept every complete chunk" if result.was_truncated else "was complete"
    print(f"Reindexed {result.bag_dir}: {result.messages} messages on {result.topics} topics ({state})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
