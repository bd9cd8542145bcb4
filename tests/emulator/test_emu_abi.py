"""The ctypes mirrors of quademu.h's structs are checked against the library's own description
(qe_abi) when it loads: a size, field offset or array length that disagrees is named."""

import ctypes as C

import pytest

from quadhil.emulator import EmulatorError
from quadhil.emulator.binding import CONSTANTS, STRUCTS, Config, check_abi, load_library


def test_binding_matches_the_library():
    check_abi(load_library())
    assert load_library().qe_abi(b"qe_config_t") == C.sizeof(Config)


def test_a_struct_of_the_wrong_size_is_named_with_both_sizes():
    class Short(C.Structure):                   # qe_config_t without its last field
        _fields_ = Config._fields_[:-1]

    with pytest.raises(EmulatorError, match=rf"struct qe_config_t is {C.sizeof(Config)} bytes "
                                            rf"in libquademu, {C.sizeof(Short)} in the "
                                            rf"binding's Short"):
        check_abi(load_library(), {"qe_config_t": Short}, {})


def test_swapped_fields_of_the_same_size_are_caught():
    fields = list(Config._fields_)
    i = [name for name, _ in fields].index("heartbeat_ms")
    fields[i], fields[i + 1] = fields[i + 1], fields[i]     # heartbeat_ms <-> boot_ms

    class Swapped(C.Structure):
        _fields_ = fields

    with pytest.raises(EmulatorError, match="qe_config_t.boot_ms is at offset"):
        check_abi(load_library(), {"qe_config_t": Swapped}, {})


def test_a_wrong_array_length_is_caught():
    n = CONSTANTS["QE_PPM_CHANNELS"]
    with pytest.raises(EmulatorError, match=f"QE_PPM_CHANNELS is {n} in libquademu, {n - 2} in"):
        check_abi(load_library(), {}, {**CONSTANTS, "QE_PPM_CHANNELS": n - 2})


def test_a_struct_the_library_does_not_know_is_named():
    with pytest.raises(EmulatorError, match="does not describe qe_nothing_t"):
        check_abi(load_library(), {"qe_nothing_t": STRUCTS["qe_fault_t"]}, {})
