/*
 * quademu.h as data: the Python binding copies its structs into ctypes by hand and checks every
 * size, offset and array length against this table when it loads the library.
 */
#include <string.h>

#include "quademu.h"

#define CONST(c) \
  { #c, c }
#define SIZE(t) \
  { #t, sizeof(t) }
#define FIELD(t, f) \
  { #t "." #f, offsetof(t, f) }

static const struct {
  const char *name;
  long value;
} abi[] = {
    CONST(QE_UARTS),
    CONST(QE_MOTORS),
    CONST(QE_PPM_CHANNELS),
    CONST(QE_MSG_LEN),
    CONST(QE_PROFILE_NAME),
    SIZE(qe_config_t),
    FIELD(qe_config_t, elf_path),
    FIELD(qe_config_t, eeprom_path),
    FIELD(qe_config_t, motor_outputs),
    FIELD(qe_config_t, vcd_path),
    FIELD(qe_config_t, vcd_signals),
    FIELD(qe_config_t, gdb_port),
    FIELD(qe_config_t, heartbeat_symbol),
    FIELD(qe_config_t, heartbeat_ms),
    FIELD(qe_config_t, boot_ms),
    FIELD(qe_config_t, raise_on_reset),
    FIELD(qe_config_t, log_level),
    FIELD(qe_config_t, ppm_pin),
    FIELD(qe_config_t, ppm_frame_us),
    FIELD(qe_config_t, ppm_mark_us),
    FIELD(qe_config_t, ppm_sync_min_us),
    FIELD(qe_config_t, bootloader_hex),
    FIELD(qe_config_t, reset_on_open),
    SIZE(qe_uart_stats_t),
    FIELD(qe_uart_stats_t, in),
    FIELD(qe_uart_stats_t, out),
    FIELD(qe_uart_stats_t, queued),
    FIELD(qe_uart_stats_t, dropped),
    FIELD(qe_uart_stats_t, xoff),
    SIZE(qe_stats_t),
    FIELD(qe_stats_t, cycles),
    FIELD(qe_stats_t, sleep_cycles),
    FIELD(qe_stats_t, resets),
    FIELD(qe_stats_t, wall_s),
    FIELD(qe_stats_t, heartbeat_addr),
    FIELD(qe_stats_t, heartbeat),
    FIELD(qe_stats_t, uart),
    FIELD(qe_stats_t, mpu6050_reads),
    FIELD(qe_stats_t, ppm_frames),
    FIELD(qe_stats_t, ppm_late_max),
    FIELD(qe_stats_t, ms5611_conversions),
    SIZE(qe_fault_t),
    FIELD(qe_fault_t, kind),
    FIELD(qe_fault_t, pc),
    FIELD(qe_fault_t, cycle),
    FIELD(qe_fault_t, message),
    SIZE(qe_endpoints_t),
    FIELD(qe_endpoints_t, pty),
    FIELD(qe_endpoints_t, tcp_port),
    SIZE(qe_profile_fn_t),
    FIELD(qe_profile_fn_t, name),
    FIELD(qe_profile_fn_t, addr),
    FIELD(qe_profile_fn_t, size),
    FIELD(qe_profile_fn_t, vector),
    SIZE(qe_profile_count_t),
    FIELD(qe_profile_count_t, cycles),
    FIELD(qe_profile_count_t, isr_cycles),
    FIELD(qe_profile_count_t, calls),
    FIELD(qe_profile_count_t, interrupts),
};

long qe_abi(const char *name) {
  for (size_t i = 0; i < sizeof abi / sizeof abi[0]; i++)
    if (!strcmp(abi[i].name, name)) return abi[i].value;
  return -1;
}
