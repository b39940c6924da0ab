"""rosbag2-compatible MCAP bags without ROS: write, read, inspect and decode to numpy."""

from .errors import (
    BagDiskFullError,
    BagError,
    BagExistsError,
    BagNotFoundError,
    EmptyBagError,
    MessageDefinitionError,
    NotABagError,
)
from .metadata import qos_profile
from .msgdefs import message_definition, parse_definition
from .reader import Bag, BagMessage, TopicInfo, open_bag
from .series import read_series
from .typehash import type_hash
from .writer import DEFAULT_CHUNK_SIZE, BagWriter

__all__ = [
    "Bag", "BagDiskFullError", "BagError", "BagExistsError", "BagMessage", "BagNotFoundError", "BagWriter",
    "DEFAULT_CHUNK_SIZE", "EmptyBagError", "MessageDefinitionError", "NotABagError",
    "TopicInfo", "message_definition", "open_bag", "parse_definition", "qos_profile",
    "read_series", "type_hash",
]
