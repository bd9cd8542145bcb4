/*
 * quademu: runs the board's exact ATmega2560 firmware ELF under simavr, in lockstep with a host
 * that owns time, or free-running at real time behind a pty and a TCP port.
 *
 * Plain C ABI so the Python package loads it with ctypes. All calls on one emulator must come
 * from one thread, except qe_bridge_stop(), which may be called from any thread.
 */
#ifndef QUADEMU_H
#define QUADEMU_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define QE_UARTS 4
#define QE_MOTORS 4
#define QE_PPM_CHANNELS 8
#define QE_MSG_LEN 256
#define QE_PROFILE_NAME 128

typedef struct qe qe_t;

/* Return value of the calls that run the firmware. */
enum {
  QE_OK = 0,
  QE_FAULT = 1,   /* supervision tripped: read it with qe_get_fault() */
  QE_STOPPED = 2, /* bridge only: qe_bridge_stop() was called */
  QE_ERROR = -1,  /* bad argument or system error: qe_last_error() */
};

enum qe_fault_kind {
  QE_FAULT_NONE = 0,
  QE_FAULT_CRASH,  /* simavr stopped the core: bad memory access, stack overflow */
  QE_FAULT_DONE,   /* sleep with interrupts disabled: the firmware can never wake */
  QE_FAULT_OPCODE, /* invalid instruction executed */
  QE_FAULT_HANG,   /* heartbeat counter stopped advancing */
  QE_FAULT_RESET,  /* a reset, reported only when raise_on_reset is set */
};

typedef struct qe_config {
  const char *elf_path;
  const char *eeprom_path;   /* NULL: EEPROM is not persisted */
  const char *motor_outputs; /* motor 1..4 timer outputs, e.g. "3C,3A,4A,3B" */
  const char *vcd_path;      /* NULL: no trace */
  const char *vcd_signals;   /* comma list: motor1..4, uartN_tx, uartN_rx, P<port><bit> */
  int gdb_port;              /* 0: no GDB server; else start halted, waiting for avr-gdb */
  /* the firmware's uint32_t tick counter in RAM (protocol.toml board.heartbeat_symbol) */
  const char *heartbeat_symbol; /* NULL: no heartbeat */
  double heartbeat_ms;          /* emulated window for the counter to advance; 0 disables */
  double boot_ms;               /* longer window for the first advance after start or reset */
  int raise_on_reset;           /* report every reset as a QE_FAULT_RESET fault */
  int log_level;                /* simavr messages at or below this level go to stderr */
  /* RC receiver signal (protocol.toml [rc]; quadhil.emulator passes that file's values) */
  const char *ppm_pin;      /* port letter and bit, e.g. "L1" (ICP5) */
  uint32_t ppm_frame_us;    /* frame period, first falling edge to the next frame's */
  uint32_t ppm_mark_us;     /* low mark that starts every channel */
  uint32_t ppm_sync_min_us; /* a gap longer than this between falling edges ends a frame */
  /* Intel hex of a bootloader: loaded into the boot section, which becomes the reset vector
   * (BOOTRST); elf_path may then be NULL, an erased application (flash 0xFF) */
  const char *bootloader_hex;
  int reset_on_open; /* bridge: opening the pty resets the board, as DTR does */
} qe_config_t;

typedef struct qe_uart_stats {
  uint64_t in;      /* bytes injected into the AVR */
  uint64_t out;     /* bytes the AVR transmitted */
  uint64_t queued;  /* bytes waiting in the host->AVR FIFO */
  uint64_t dropped; /* bytes simavr discarded (RX overrun): 0 unless something is wrong */
  uint64_t xoff;    /* times simavr's RX buffer filled and paused the pump */
} qe_uart_stats_t;

typedef struct qe_stats {
  uint64_t cycles;
  uint64_t sleep_cycles; /* cycles fast-forwarded while the core slept */
  uint64_t resets;
  double wall_s;          /* wall time spent running the core */
  int32_t heartbeat_addr; /* data address of the heartbeat, -1 if the ELF lacks it */
  uint32_t heartbeat;     /* its current value */
  qe_uart_stats_t uart[QE_UARTS];
  uint64_t mpu6050_reads;      /* SLA+R transactions the MPU-6050 answered */
  uint64_t ppm_frames;         /* complete PPM frames driven onto the pin */
  uint32_t ppm_late_max;       /* the most cycles a PPM edge lagged its exact cycle */
  uint64_t ms5611_conversions; /* conversions the MS5611 completed */
} qe_stats_t;

typedef struct qe_fault {
  int kind;    /* enum qe_fault_kind */
  uint32_t pc; /* byte address */
  uint64_t cycle;
  char message[QE_MSG_LEN];
} qe_fault_t;

typedef struct qe_endpoints {
  char pty[128]; /* slave path, empty if no pty */
  int tcp_port;  /* bound port, 0 if no TCP server */
} qe_endpoints_t;

typedef struct qe_profile_fn {
  char name[QE_PROFILE_NAME]; /* the ELF's symbol (C++ names mangled), or "(unattributed)" */
  uint32_t addr;              /* byte address of its first instruction */
  uint32_t size;              /* bytes of code charged to it, vector slots included */
  int32_t vector;             /* the interrupt vector it handles; -1 none, -2 several */
} qe_profile_fn_t;

typedef struct qe_profile_count {
  uint64_t cycles;     /* executing its code; a handler's include the interrupt entry */
  uint64_t isr_cycles; /* of those, inside an interrupt */
  uint64_t calls;      /* entries at its first instruction from other code */
  uint64_t interrupts; /* times the core entered it as an interrupt handler */
} qe_profile_count_t;

/* Defaults for everything but elf_path. */
void qe_config_init(qe_config_t *cfg);

/* The ABI of this header as data, for bindings that mirror its structs by hand: "qe_stats_t"
 * gives its size, "qe_stats_t.uart" a field's offset, "QE_UARTS" a constant; -1 if unknown. */
long qe_abi(const char *name);

/* NULL on failure, with the reason in err. */
qe_t *qe_open(const qe_config_t *cfg, char *err, size_t errlen);
/* Saves the EEPROM, closes the trace and the bridge, frees everything. */
void qe_close(qe_t *e);
const char *qe_last_error(const qe_t *e);

uint64_t qe_cycle(const qe_t *e);
uint32_t qe_frequency(const qe_t *e);

/* Advance to an absolute cycle (never beyond it by more than one instruction). */
int qe_run_to(qe_t *e, uint64_t cycle);
int qe_step(qe_t *e, uint64_t cycles);
/* The closed loop's whole step in one call: queue data on a UART, step, read the motors. */
int qe_step_io(qe_t *e, uint64_t cycles, int port, const uint8_t *data, size_t len,
               double motors_us[QE_MOTORS]);

/* Host->AVR bytes are queued without limit and fed to the AVR only while it signals XON. */
int qe_uart_write(qe_t *e, int port, const uint8_t *data, size_t len);
/* AVR->host bytes transmitted since the last read; returns the count copied (at most cap). */
size_t qe_uart_read(qe_t *e, int port, uint8_t *buf, size_t cap);

/* Pulse widths in microseconds from the timer registers; 0 where no PWM reaches the pin. */
void qe_motors_us(const qe_t *e, double motors_us[QE_MOTORS]);

/* Time the compare-output pin edges of the motor outputs (validation of qe_motors_us). */
int qe_edge_capture(qe_t *e, int enable);
/* High-time widths in cycles captured since the last call, oldest first; returns the count. */
size_t qe_edge_widths(qe_t *e, int motor, uint32_t *cycles, size_t cap);

void qe_get_stats(const qe_t *e, qe_stats_t *s);
/* The fault that ended the last run. A reset fault is cleared by reading it, the rest stay. */
int qe_get_fault(qe_t *e, qe_fault_t *f);

/* Copy of the emulated EEPROM; returns its size. */
size_t qe_eeprom(const qe_t *e, uint8_t *buf, size_t cap);
/* Writes the EEPROM file now if it differs from the live EEPROM (it is otherwise written once
 * the firmware's writes have been quiet for a while, and at close). QE_OK or QE_ERROR. */
int qe_eeprom_flush(qe_t *e);
/* Copy of the flash (what a bootloader wrote); returns its size. */
size_t qe_flash(const qe_t *e, uint8_t *buf, size_t cap);

/* MPU-6050 on TWI 0 at a 7-bit address (0x68; 0x69 with AD0 high), lying flat and still (+1 g on
 * its z axis, 25 deg C) until qe_mpu6050_set. Without one the bus is empty: transfers are NACKed.
 */
int qe_mpu6050_attach(qe_t *e, int addr);
/* Its next sample, in the sensor frame: rad/s, m/s^2 (specific force), deg C. The chip scales
 * them by its configured ranges when the firmware starts a read, saturating at int16. */
int qe_mpu6050_set(qe_t *e, const double gyro_radps[3], const double accel_mps2[3], double temp_c);

/* MS5611 barometer on TWI 0 beside the MPU-6050, at 0x77 (CSB low; 0x76 with CSB high), in
 * the standard atmosphere at sea level (101325 Pa, 25 deg C) until qe_ms5611_set. */
int qe_ms5611_attach(qe_t *e, int addr);
/* The pressure and temperature its next conversions measure (Pa within 1000..120000, deg C
 * within -40..85): the raw values are those the datasheet's compensation turns into them. */
int qe_ms5611_set(qe_t *e, double pressure_pa, double temp_c);
/* Another part's PROM, the eight 16-bit words as given (word 7's CRC-4 is not recomputed, so a
 * corrupt PROM can be modelled); C1..C6 must be nonzero. */
int qe_ms5611_prom_set(qe_t *e, const uint16_t prom[8]);

/* RC receiver on ppm_pin: off (no receiver: the pin is untouched) until enabled. Channel values
 * in us (longer than the mark) take effect at the next frame. Disabling is a signal loss: the
 * line stays idle high. */
int qe_ppm_set(qe_t *e, const uint16_t us[QE_PPM_CHANNELS]);
int qe_ppm_enable(qe_t *e, int on);

/* A battery on ADC channel 0-15 through a divider (battery volts per pin volt): `volts` with
 * no load, sagging linearly by `sag_v` at full throttle on all motors. None until set. */
int qe_battery_set(qe_t *e, int channel, double divider, double volts, double sag_v);
/* Cycle profiler of the lockstep calls: every cycle not asleep is charged to the function of the
 * ELF's symbol table it ran in and to the flash word it ran at. Counters accumulate from the
 * first enable on; disabled (the default) the run loop is the plain one. Not with the GDB
 * server, not in the bridge. */
int qe_profile_enable(qe_t *e, int on);
/* The rows, by address, the last being the unattributed code; return the row count (copies at
 * most cap), 0 before the first enable. */
size_t qe_profile_functions(const qe_t *e, qe_profile_fn_t *out, size_t cap);
size_t qe_profile_counts(const qe_t *e, qe_profile_count_t *out, size_t cap);
/* Cycles per flash word, an interrupt's entry at its vector slot; returns the word count. */
size_t qe_profile_word_cycles(const qe_t *e, uint64_t *out, size_t cap);
/* The row of every flash word (its function's index in the rows); returns the word count. */
size_t qe_profile_word_rows(const qe_t *e, uint32_t *out, size_t cap);

/* Free-running bridge of UART0: a pty and/or a TCP server (port 0 picks one). The board link
 * has one owner at a time: the first endpoint to send owns it, gets the board's replies alone,
 * and keeps it until it has sent nothing for QE_BRIDGE_IDLE_MS (or disconnects); meanwhile the
 * other endpoint's bytes are dropped and a TCP client that sends nothing for that long is
 * disconnected. */
#define QE_BRIDGE_IDLE_MS 2000
int qe_bridge_open(qe_t *e, int pty, const char *bind_addr, int tcp_port, qe_endpoints_t *out);
/* Run paced at realtime_factor x real time for about wall_s seconds, then return QE_OK. */
int qe_bridge_run(qe_t *e, double realtime_factor, double wall_s);
void qe_bridge_stop(qe_t *e);
void qe_bridge_close(qe_t *e);

#ifdef __cplusplus
}
#endif

#endif
