"""A board that speaks just enough MSP for gain tuning (QH_GAINS, QH_SET_GAINS, EEPROM_WRITE,
IDENT), served on a loopback TCP port so the CLI reaches it as --target socket://127.0.0.1:PORT
through the real MSP client."""

from __future__ import annotations

import json
import socket
import threading
from pathlib import Path

from quadhil.board import msp
from quadhil import protocol
from quadhil.experiments import default_gains


class FakeBoard:
    def __init__(self, eeprom: Path | None = None) -> None:
        self.proto = protocol.load()
        self.names = [lp["name"] for lp in self.proto.loops]
        self.eeprom = eeprom
        self.gains = default_gains()
        if eeprom and eeprom.exists():
            self.gains.update(json.loads(eeprom.read_text()))
        self.log: list[str] = []
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(4)
        self.port = self.sock.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self._stop = False
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        self.sock.settimeout(0.1)
        while not self._stop:
            try:
                conn, _ = self.sock.accept()
            except (TimeoutError, socket.timeout):
                continue
            except OSError:
                return
            with conn:
                conn.settimeout(0.1)
                parser = msp.FrameParser()
                while not self._stop:
                    try:
                        data = conn.recv(4096)
                    except (TimeoutError, socket.timeout):
                        continue
                    if not data:
                        break
                    for direction, cmd, payload in parser.feed(data):
                        if direction == "<":
                            conn.sendall(self._handle(cmd, payload))

    def _handle(self, cmd: int, payload: bytes) -> bytes:
        m = self.proto.by_id(cmd)
        name = m.name if m else f"#{cmd}"
        self.log.append(name)
        if name == "QH_GAINS":
            i = m.inp.unpack(payload)["loop"]
            if i >= len(self.names):
                return msp.encode(cmd, b"", b"!")
            g = self.gains[self.names[i]]
            return msp.encode(cmd, m.out.pack({"loop": i, **g}), b">")
        if name == "QH_SET_GAINS":
            v = m.inp.unpack(payload)
            if v["loop"] >= len(self.names):
                return msp.encode(cmd, b"", b"!")
            self.gains[self.names[v["loop"]]] = {k: v[k] for k in
                                                 ("kp", "ki", "kd", "i_limit", "out_limit")}
            return msp.encode(cmd, b"", b">")
        if name == "EEPROM_WRITE":
            if self.eeprom:
                self.eeprom.write_text(json.dumps(self.gains))
            return msp.encode(cmd, b"", b">")
        return msp.encode(cmd, b"", b"!")

    def close(self) -> None:
        self._stop = True
        self.thread.join(timeout=2)
        self.sock.close()
