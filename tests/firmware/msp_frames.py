"""Request frames for the emulated-board tests, laid out per protocol.toml."""

from quadhil import protocol
from quadhil.board import msp

P = protocol.load()


def request(name, **values):
    m = P[name]
    return msp.encode(m.id, m.inp.pack(values) if m.inp else b"")


def hil(seq=0, pitch=0):
    return request("QH_HIL_STATE", seq=seq, roll=0, pitch=pitch, yaw=0, p=0, q=0, r=0, x=0, y=0,
                   z=0, vx=0, vy=0, vz=0)
