/* State shared by the emulator's source files; each file owns one concern. */
#ifndef QE_INTERNAL_H
#define QE_INTERNAL_H

#include <stdatomic.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_vcd_file.h>

#include "quademu.h"

#define QE_EDGE_RING 256
#define QE_RESET_HOOKS 8
#define QE_MPU_REGS 128
#define QE_MS5611_PROM 8 /* 16-bit PROM words */
#define QE_PPM_EDGES                                                          \
  (2 * QE_PPM_CHANNELS + 2) /* a fall and a rise per channel and the end mark \
                             */

/* Bits of qe.event, set from simavr callbacks and handled by the run loop between instructions. */
enum {
  QE_EV_RESET = 1 << 0,
  QE_EV_OPCODE = 1 << 1,
  QE_EV_HANG = 1 << 2,
};

typedef struct qe_profile qe_profile_t;
typedef void (*qe_reset_hook_t)(qe_t *e, void *param);

typedef struct qe_bytes { /* a growable ring of bytes */
  uint8_t *buf;
  size_t head, len, cap;
} qe_bytes_t;

typedef struct qe_uart {
  avr_irq_t *irq; /* UART_IRQ_COUNT IRQs of this port */
  int xon;
  qe_bytes_t rx; /* host->AVR ring queue */
  qe_bytes_t tx; /* AVR->host bytes not read yet */
  qe_uart_stats_t st;
} qe_uart_t;

typedef struct qe_motor {
  avr_t *avr;
  uint16_t tccra, tccrb, icr, ocr, ddr; /* data addresses */
  uint8_t com_shift, ddr_bit;
  avr_irq_t *pin; /* TIMER_IRQ_OUT_COMP + channel */
  int level;
  uint64_t rise;
  uint32_t ring[QE_EDGE_RING];
  size_t count; /* widths in ring, up to QE_EDGE_RING */
  size_t next;
} qe_motor_t;

typedef struct qe_mpu6050 {
  avr_irq_t *twi; /* TWI_IRQ_COUNT IRQs of TWI 0 */
  uint8_t addr;   /* 7-bit address, 0: not attached */
  uint8_t reg[QE_MPU_REGS];
  uint8_t ptr;                    /* register pointer: kept across a repeated start */
  int selected;                   /* addressed since the last START */
  unsigned written;               /* bytes written since SLA+W: the first sets the pointer */
  double gyro[3], accel[3], temp; /* host values, sensor frame, SI units */
  uint64_t reads;
} qe_mpu6050_t;

typedef struct qe_ms5611 {
  avr_t *avr;
  avr_irq_t *twi; /* TWI_IRQ_COUNT IRQs of TWI 0 */
  uint8_t addr;   /* 7-bit address, 0: not attached */
  int selected;   /* addressed since the last START */
  uint16_t prom[QE_MS5611_PROM];
  uint8_t out[3]; /* the answer of the last command, read by SLA+R */
  uint8_t out_len, out_pos;
  uint8_t kind;               /* the running conversion's command: D1 or D2 */
  int converting, spoiled;    /* spoiled: an ADC READ came during it */
  uint64_t end;               /* cycle the running conversion ends */
  uint32_t adc;               /* the latest result, 0 once read */
  double pressure_pa, temp_c; /* host values */
  uint64_t conversions;
} qe_ms5611_t;

typedef struct qe_ppm {
  avr_irq_t *pin;
  char port;
  uint8_t bit;
  uint16_t r_pin; /* PINx data address */
  uint32_t mark_us;
  uint64_t mark, frame, gap;    /* cycles; gap: the sync gap between falling edges */
  uint16_t us[QE_PPM_CHANNELS]; /* values for the next frame */
  int have_values, on, driven, level;
  uint64_t edge[QE_PPM_EDGES]; /* this frame's edges, cycles after its start */
  uint64_t start, period;      /* this frame's first cycle and length */
  int next;                    /* index of the next edge */
  uint64_t frames;
  uint32_t late_max;
} qe_ppm_t;

typedef struct qe_battery {
  avr_irq_t *adc; /* ADC_IRQ_COUNT IRQs; NULL until a battery is set */
  int channel;
  double divider, volts, sag_v; /* battery V per pin V; open-circuit V; drop at full load */
} qe_battery_t;

typedef struct qe_bridge {
  int pty_master, pty_slave; /* the slave is held open so the master never hangs up,
                              * unless a slave open resets the board */
  int reset_on_open, slave_open;
  int listen_fd, client_fd;
  int owner;                      /* QE_OWNER_*: who the board link answers */
  double owner_seen, client_seen; /* wall time of the owner's, the client's last byte */
  int dropped_from;               /* the endpoint last told its bytes are dropped */
  uint64_t base_cycle;
  double base_wall;
  atomic_int stop;
} qe_bridge_t;

struct qe {
  avr_t *avr;
  elf_firmware_t fw;
  char *elf_path;
  char err[QE_MSG_LEN];
  uint64_t target; /* latest run_to target: the grid qe_step advances on */
  int raise_on_reset, log_level;
  uint32_t boot_pc; /* reset vector in the boot section; 0: no bootloader */

  unsigned event;
  void (*core_reset)(avr_t *avr);
  struct {
    qe_reset_hook_t fn;
    void *param;
  } reset_hooks[QE_RESET_HOOKS];
  int n_reset_hooks;

  qe_fault_t fault;
  char last_error[QE_MSG_LEN]; /* latest simavr error message, explains a crash */
  uint32_t last_error_pc;

  /* heartbeat */
  char *hb_symbol;
  int32_t hb_addr;
  uint32_t hb_last;
  uint64_t hb_changed; /* cycle the counter was last seen to change */
  int hb_started;      /* it changed since the last start or reset */
  uint64_t hb_window, hb_boot, hb_period;

  uint64_t resets, sleep_cycles;
  double wall_s;

  qe_uart_t uart[QE_UARTS];
  qe_motor_t motor[QE_MOTORS];
  int edge_capture;
  qe_mpu6050_t mpu;
  qe_ms5611_t baro;
  qe_ppm_t ppm;
  qe_battery_t battery;

  char *eeprom_path;
  uint8_t *eeprom_saved; /* contents last written to the file */
  size_t eeprom_size;
  int eeprom_dirty;
  avr_cycle_count_t eeprom_written; /* cycle of the firmware's last EEPROM write */

  avr_vcd_t *vcd;
  qe_bridge_t bridge;
  qe_profile_t *prof; /* NULL until the profiler is first enabled */
};

static inline qe_t *qe_of(avr_t *avr) { return avr ? avr->custom.data : NULL; }

/* The run step's sleep, as simavr's: a sleeping core with interrupts off can never wake and
 * ends the run (cpu_Done); otherwise it sleeps to the next cycle timer. Returns 0 on cpu_Done. */
static inline int qe_sleep_step(avr_t *avr, avr_cycle_count_t sleep) {
  if (avr->state != cpu_Sleeping) return 1;
  if (!avr->sreg[S_I]) {
    AVR_LOG(avr, LOG_TRACE, "sleeping with interrupts off: the run ends\n");
    avr->state = cpu_Done;
    return 0;
  }
  avr->sleep(avr, sleep);
  avr->cycle += 1 + sleep;
  return 1;
}

/* Multi-byte AVR values are little-endian in data space. */
static inline uint16_t qe_read_u16(const avr_t *avr, uint16_t addr) {
  return avr->data[addr] | avr->data[addr + 1] << 8;
}

static inline uint32_t qe_read_u32(const avr_t *avr, uint16_t addr) {
  return qe_read_u16(avr, addr) | (uint32_t)qe_read_u16(avr, addr + 2) << 16;
}

void qe_set_error(qe_t *e, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Parts that must restore state after a reset (simavr cancels all cycle timers) register here. */
void qe_on_reset(qe_t *e, qe_reset_hook_t fn, void *param);
void qe_run_reset_hooks(qe_t *e);
double qe_wall_now(void);

/* elf.c */
int qe_elf_check(const char *path, const char *hb_symbol, int32_t *hb_addr, char *err,
                 size_t errlen);

/* supervise.c */
void qe_logger_install(void);
void qe_supervise_init(qe_t *e, const qe_config_t *cfg);
/* Handle what the run loop flagged; returns nonzero when a fault ends the run. */
int qe_supervise(qe_t *e, int state);
void qe_fault_set(qe_t *e, int kind, uint32_t pc, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* uart.c */
int qe_uart_init(qe_t *e);
void qe_uart_free(qe_t *e);

/* motors.c */
int qe_motors_init(qe_t *e, const char *outputs);

/* ppm.c */
int qe_ppm_init(qe_t *e, const qe_config_t *cfg);

/* eeprom.c */
int qe_eeprom_init(qe_t *e, const char *path);
int qe_eeprom_sync(qe_t *e);
void qe_eeprom_free(qe_t *e);

/* debug.c */
int qe_vcd_init(qe_t *e, const char *path, const char *signals);
void qe_vcd_close(qe_t *e);
int qe_gdb_init(qe_t *e, int port);

/* boot.c */
int qe_boot_init(qe_t *e, const char *hex_path);
/* profile.c */
int qe_profiling(const qe_t *e);
/* avr_run() with every cycle charged to the profile */
int qe_profiled_run(avr_t *avr);
void qe_profile_free(qe_t *e);

/* bridge.c */
void qe_bridge_init(qe_t *e);

#endif
