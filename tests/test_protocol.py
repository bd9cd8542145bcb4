"""The protocol source of truth: generated firmware header and docs are current, and the host
codec round-trips every layout."""

import dataclasses
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from quadhil import protocol

ROOT = Path(__file__).resolve().parent.parent


def test_generated_files_are_current():
    r = subprocess.run([sys.executable, "scripts/gen_protocol.py", "--check"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_ids_unique_and_custom_ids_in_fork_range():
    p = protocol.load()
    ids = [m.id for m in p.messages.values()]
    assert len(ids) == len(set(ids))
    for m in p.messages.values():
        if m.name.startswith("QH_"):
            assert 50 <= m.id <= 99, m.name


def test_requests_fit_multiwii_input_buffer():
    p = protocol.load()
    for m in p.messages.values():
        if m.inp is not None:
            assert m.inp.size <= p.raw["link"]["msp_payload_max"], m.name


def test_hil_frame_leaves_room_on_the_link():
    # 115200 baud 8N1 carries 92 bytes per 8 ms period; the HIL frame (6 bytes of framing)
    # must leave room for replies in the same period.
    p = protocol.load()
    frame = p["QH_HIL_STATE"].inp.size + 6
    assert frame <= 46


@pytest.mark.parametrize("name", [m for m in protocol.load().messages])
def test_layout_round_trip(name):
    m = protocol.load()[name]
    for lay in (m.inp, m.out):
        if lay is None:
            continue
        values = {f.name: ([1] * f.count if f.count > 1 else 1) for f in lay.fields}
        packed = lay.pack(values)
        assert len(packed) == lay.size
        assert lay.unpack(packed) == values


def test_bad_values_are_named():
    lay = protocol.load()["QH_HIL_STATE"].inp
    with pytest.raises(ValueError):
        lay.pack({f.name: 70000 for f in lay.fields})
    with pytest.raises(ValueError, match="needs 8"):
        protocol.load()["SET_RAW_RC"].inp.pack({"channel": [1500] * 3})


def packer_offsets(header: str, name: str) -> dict:
    """field -> (offset, size) as the generated packer of struct name writes them."""
    body = header.split(f"inline uint8_t pack(const {name}& v, uint8_t* p) {{")[1].split("}")[0]
    out = {}
    for line in body.strip().splitlines()[:-1]:  # memcpy(p + at, [&]v.name, size);
        at, ref, size = line.strip().removeprefix("memcpy(p + ").removesuffix(");").split(", ")
        out[ref.lstrip("&").removeprefix("v.")] = (int(at), int(size))
    return out


def host_offsets(layout) -> dict:
    out, at = {}, 0
    for f in layout.fields:
        size = struct.calcsize("<" + protocol.TYPE_CODES[f.type]) * f.count
        out[f.name] = (at, size)
        at += size
    return out


@pytest.mark.parametrize("order", ["as is", "reversed"])
def test_every_reply_packer_writes_the_fields_where_the_host_reads_them(order):
    """The generated packers against protocol.py's layouts, for the toml as it is and with
    every reply's fields reversed: a reorder moves both (the handler fills fields by name)."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import gen_protocol
    p = protocol.load()
    if order == "reversed":
        msgs = {n: dataclasses.replace(m, out=protocol.Layout(m.out.fields[::-1])) if m.out else m
                for n, m in p.messages.items()}
        p = protocol.Protocol(p.raw, msgs)
    header = gen_protocol.header(p)
    checked = 0
    for m in p.messages.values():
        if m.out is None:
            continue
        name = f"{gen_protocol.camel(m.name)}Out"
        alias = f"using {name} = "  # a layout shared with an earlier message's struct
        if alias in header:
            name = header.split(alias)[1].split(";")[0]
        assert packer_offsets(header, name) == host_offsets(m.out), m.name
        checked += 1
    assert checked == sum(m.reply == "data" and m.text is None for m in p.messages.values())
