"""MultiWii 2.4's settings on the firmware under the emulator: everything a ground tool writes
(SET_PID's 30 bytes, RC tuning, boxes, MISC, servo settings, trims) survives EEPROM_WRITE and a
reboot; ACC_CALIBRATION levels the emulated MPU-6050's reading and keeps the zero; ALTITUDE
reports the barometer's estimate; the transmitter arms the board beside the HIL stream."""

from quadhil import emulator, protocol
from test_emulated_board import Board

from msp_frames import hil, request

P = protocol.load()
G = 9.80665
ONE_G_MW = 512  # RAW_IMU's accelerometer counts per g

SETTINGS = {  # a set message -> its values and the get that reads them back
    "SET_PID": ({"pid": list(range(1, 31))}, "PID"),
    "SET_RC_TUNING": ({"rc_rate": 100, "rc_expo": 20, "roll_pitch_rate": 30, "yaw_rate": 40,
                       "dyn_thr_pid": 50, "thr_mid": 45, "thr_expo": 10}, "RC_TUNING"),
    "SET_BOX": ({"box": [1 << 5, 1 << 8]}, "BOX"),
    "SET_ACC_TRIM": ({"roll": -7, "pitch": 12}, "ACC_TRIM"),
    "SET_SERVO_CONF": ({"conf": [(5 * i + 3) % 256 for i in range(56)]}, "SERVO_CONF"),
}
MISC = {"power_trigger": 3, "min_throttle": 1150, "max_throttle": 2000, "min_command": 1000,
        "failsafe_throttle": 1200, "arm_count": 0, "lifetime": 0, "mag_declination": -35,
        "vbat_scale": 131, "vbat_warn1": 107, "vbat_warn2": 99, "vbat_crit": 93}


def ask_slow(b, name, **values):
    """A request whose handling takes longer than Board.ask waits: SET_PID retuning all six
    loops keeps the loop busy ~17 ms."""
    b.emu.uart_write(0, request(name, **values))
    b.steps(5)
    frames = [f for f in b.parser.feed(b.emu.uart_read(0)) if f[1] == P[name].id]
    assert [d for d, _, _ in frames] == [">"], frames


def test_a_ground_tools_settings_persist_across_a_reboot(elf, tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Board(emu)
        defaults = {get: b.ask(get) for _, get in SETTINGS.values()}
        for name, (values, get) in SETTINGS.items():
            ask_slow(b, name, **values)
            assert b.ask(get) == values, name
        assert b.ask("SET_MISC", **MISC) == {}
        assert b.ask("EEPROM_WRITE") == {}
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:
        b = Board(emu)
        assert b.ask("QH_BOARD_INFO")["config_status"] == 0
        for name, (values, get) in SETTINGS.items():
            assert b.ask(get) == values, name
        assert b.ask("MISC") == MISC
        ask_slow(b, "RESET_CONF")
        assert {get: b.ask(get) for _, get in SETTINGS.values()} == defaults
    with emulator.Emulator(elf, eeprom_path=eeprom) as emu:  # RESET_CONF saved them
        b = Board(emu)
        assert {get: b.ask(get) for _, get in SETTINGS.values()} == defaults
        assert defaults["PID"]["pid"][21:24] == [90, 10, 100]  # 2.4's LEVEL


def test_acc_calibration_levels_the_reading_and_saves_it(elf, tmp_path):
    eeprom = tmp_path / "eeprom.bin"
    bias = (0.35, -0.2, 0.5)  # m/s^2 on the chip's axes, z up
    with emulator.Emulator(elf, eeprom_path=eeprom, mpu6050=True) as emu:
        b = Board(emu)
        emu.mpu6050_set((0, 0, 0), (bias[0], bias[1], G + bias[2]))
        b.steps(5)
        acc = b.ask("RAW_IMU")["acc"]
        assert abs(acc[0] - bias[0] / G * ONE_G_MW) <= 2 and acc[0] > 10, acc
        assert b.ask("ACC_CALIBRATION") == {}
        b.steps(270)  # 512 samples at 250 Hz: 2.05 s
        acc = b.ask("RAW_IMU")["acc"]
        assert [abs(a) <= 1 for a in acc[:2]] == [True, True] and abs(acc[2] - ONE_G_MW) <= 1, acc
    with emulator.Emulator(elf, eeprom_path=eeprom, mpu6050=True) as emu:
        b = Board(emu)
        emu.mpu6050_set((0, 0, 0), (bias[0], bias[1], G + bias[2]))
        b.steps(5)
        acc = b.ask("RAW_IMU")["acc"]
        assert [abs(a) <= 1 for a in acc[:2]] == [True, True] and abs(acc[2] - ONE_G_MW) <= 1, acc


def test_altitude_is_the_barometers_estimate(elf, tmp_path):
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin", mpu6050=True,
                           ms5611=True) as emu:
        b = Board(emu)
        emu.mpu6050_set((0, 0, 0), (0, 0, G))
        emu.ms5611_set(101325.0)
        b.steps(60)             # the estimator's origin: its first 32 pressures
        assert abs(b.ask("ALTITUDE")["altitude"]) <= 5
        emu.ms5611_set(101325.0 - 12.0 * 2)  # ~2 m up (12 Pa per metre near sea level)
        b.steps(400)            # 3.2 s to settle
        alt = b.ask("ALTITUDE")
        assert 170 <= alt["altitude"] <= 230 and abs(alt["vario"]) <= 10, alt


def test_the_transmitter_arms_beside_the_hil_stream(elf, tmp_path):
    """The default configuration (source hil, setpoint host): the ARM box (AUX1 high) and the
    arm sticks through SET_RAW_RC arm the board while HIL states stream; without the stream
    (no state to fly on, the HIL source's own rule) they do not."""
    with emulator.Emulator(elf, eeprom_path=tmp_path / "eeprom.bin") as emu:
        b = Board(emu)

        def rc(aux1=1000, yaw=1500, steps=3):
            ch = [1500, 1500, yaw, 1000, aux1, 1000, 1000, 1000]
            b.steps(steps, lambda i: hil(i) + request("SET_RAW_RC", channel=ch))

        def armed():
            return b.ask("QH_TELEMETRY")["flags"] & 1

        rc()
        rc(aux1=2000)
        assert armed()
        rc(aux1=1000)
        assert not armed()
        rc(yaw=2000, steps=140)  # yaw right, throttle low, held > 1 s
        assert armed()
        rc(yaw=1000, steps=140)
        assert not armed()
        b.steps(20)              # the HIL stream stops: failsafe, no state
        for _ in range(2):
            ch = [1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000]
            b.steps(3, request("SET_RAW_RC", channel=ch))
            ch[4] = 2000
            b.steps(3, request("SET_RAW_RC", channel=ch))
        assert not armed()
