"""The board's configuration (QH_CONFIG / QH_SET_CONFIG): field names, the enum fields given by
name (state source, setpoint source), and parsing NAME=VALUE settings against them."""

from __future__ import annotations

from quadhil import protocol
from quadhil.board.msp import ErrorFrame
from quadhil.errors import InputError

ENUM_FIELDS = ("source", "setpoint_source")


def fields() -> list[str]:
    return [f.name for f in protocol.load()["QH_SET_CONFIG"].inp.fields]


def enum_values(field: str) -> dict[str, int]:
    return protocol.load().enum(field)


def check_choice(field: str, name: str | None) -> None:
    """A ValueError naming the valid choices if `name` is not one of `field`'s enum names."""
    if name is not None and name not in enum_values(field):
        raise InputError(f"{field} must be one of {sorted(enum_values(field))}, got {name!r}")


def with_choices(config: dict, **choices: str | None) -> dict:
    """config with the named enum fields (None: unchanged) set by name."""
    out = dict(config)
    for field, name in choices.items():
        if name is not None:
            check_choice(field, name)
            out[field] = enum_values(field)[name]
    return out


def apply_settings(config: dict, items: list[str]) -> dict:
    """config with NAME=VALUE settings applied (enum fields by name, the rest whole numbers);
    a ValueError names the bad item."""
    out = dict(config)
    names = fields()
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or key not in names:
            raise InputError(f"expected NAME=VALUE with NAME one of {', '.join(names)}, "
                             f"got {item!r}")
        if key in ENUM_FIELDS:
            if value not in enum_values(key):
                raise InputError(f"{key} must be one of {', '.join(enum_values(key))}, "
                                 f"not {value!r}")
            out[key] = enum_values(key)[value]
        elif not value.isdigit():
            raise InputError(f"{key} needs a whole number, got {value!r}")
        else:
            out[key] = int(value)
    return out


def named(config: dict) -> dict:
    """config with the enum fields shown by name."""
    out = dict(config)
    for field in ENUM_FIELDS:
        if field in out:
            names = {v: k for k, v in enum_values(field).items()}
            out[field] = names.get(out[field], out[field])
    return out


_NOT_LOADED = {"defaults_bad_checksum": "its EEPROM config is corrupt (no slot passes its CRC)",
               "defaults_old_layout": "its EEPROM holds another config layout",
               "defaults_erased": "its EEPROM is erased (never saved)"}


def not_loaded_warning(client) -> str | None:
    """A one-line warning when the board did not load its EEPROM config and flies the
    firmware's defaults (QH_BOARD_INFO.config_status); None when it did, or when the board is
    not running this firmware."""
    try:
        info = client.request("QH_BOARD_INFO")
    except ErrorFrame:
        return None
    names = {v: k for k, v in enum_values("config_status").items()}
    status = names.get(info["config_status"], str(info["config_status"]))
    if status == "loaded":
        return None
    if status == "loaded_slot_corrupt":
        return (f"{client.t.name}: one of the board's two EEPROM config slots is corrupt; it "
                "flies the other, valid one (the next --save rewrites the corrupt slot)")
    why = _NOT_LOADED.get(status, f"config_status {status}")
    return (f"{client.t.name}: the board flies the firmware's defaults: {why}; a config "
            "change with --save writes a valid one")
