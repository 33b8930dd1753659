"""Motion interchange: Choregraphe Python exports, resinhr's JSON, NAOqi call arguments."""

from resinhr.motion.formats.choregraphe import dump_choregraphe, parse_choregraphe
from resinhr.motion.formats.io import MAX_FILE_BYTES, load_motion, read_motion_text, save_motion
from resinhr.motion.formats.jsonfmt import dump_json, parse_json
from resinhr.motion.formats.naoqi_args import from_naoqi_args, to_naoqi_args

__all__ = [
    "MAX_FILE_BYTES",
    "dump_choregraphe",
    "dump_json",
    "from_naoqi_args",
    "load_motion",
    "parse_choregraphe",
    "parse_json",
    "read_motion_text",
    "save_motion",
    "to_naoqi_args",
]
