/*
 * Lockstep core: loads the ELF into an ATmega2560, fixes the simavr defaults that would tie it to
 * the wall clock, and advances it to absolute cycle targets set by the host.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <avr_extint.h>
#include <sim_core.h>

#include "qe_internal.h"

#define QE_MCU "atmega2560"
#define QE_F_CPU 16000000

void qe_set_error(qe_t *e, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(e->err, sizeof e->err, fmt, ap);
  va_end(ap);
}

const char *qe_last_error(const qe_t *e) { return e->err; }

double qe_wall_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

void qe_on_reset(qe_t *e, qe_reset_hook_t fn, void *param) {
  if (e->n_reset_hooks == QE_RESET_HOOKS)
    abort(); /* a fixed set of parts registers here: more is a build mistake */
  e->reset_hooks[e->n_reset_hooks].fn = fn;
  e->reset_hooks[e->n_reset_hooks].param = param;
  e->n_reset_hooks++;
}

void qe_run_reset_hooks(qe_t *e) {
  for (int i = 0; i < e->n_reset_hooks; i++) e->reset_hooks[i].fn(e, e->reset_hooks[i].param);
}

/* simavr's default sleep callback usleeps to follow the wall clock; here the host owns time, so a
 * sleeping core is simply fast-forwarded and the skipped cycles are counted. */
static void sleep_cb(avr_t *avr, avr_cycle_count_t how_long) {
  qe_of(avr)->sleep_cycles += how_long + 1;
}

/* With ISCn = 00 and the pin low, simavr polls INT0-7 every cycle even when masked: ~10x slower
 * and no sleep fast-forward. Every reset turns the polling back on. */
static void no_level_polling(qe_t *e, void *param) {
  (void)param;
  for (int i = 0; i < 8; i++) avr_extint_set_strict_lvl_trig(e->avr, i, 0);
}

/* Runs inside avr_reset() before the peripherals reset: only flag it, the run loop finishes it. */
static void core_reset(avr_t *avr) {
  qe_t *e = qe_of(avr);
  if (e->core_reset) e->core_reset(avr);
  e->event |= QE_EV_RESET;
}

void qe_config_init(qe_config_t *cfg) {
  memset(cfg, 0, sizeof *cfg);
  cfg->motor_outputs = "3C,3A,4A,3B";
  cfg->heartbeat_symbol = "qh_tick_count";
  cfg->heartbeat_ms = 50;
  cfg->boot_ms = 1000;
  cfg->log_level = LOG_ERROR;
  cfg->ppm_pin = "L1";
  cfg->ppm_frame_us = 22500;
  cfg->ppm_mark_us = 300;
  cfg->ppm_sync_min_us = 3000;
}

static void free_firmware(elf_firmware_t *fw) {
  free(fw->flash);
  free(fw->eeprom);
  free(fw->fuse);
  free(fw->lockbits);
  for (uint32_t i = 0; i < fw->symbolcount; i++) free(fw->symbol[i]);
  free(fw->symbol);
}

qe_t *qe_open(const qe_config_t *cfg, char *err, size_t errlen) {
  int32_t hb_addr = -1;
  qe_logger_install();
  if (!cfg->elf_path && !cfg->bootloader_hex) {
    snprintf(err, errlen, "no firmware ELF given");
    return NULL;
  }
  if (cfg->elf_path && qe_elf_check(cfg->elf_path, cfg->heartbeat_symbol, &hb_addr, err, errlen))
    return NULL;

  qe_t *e = calloc(1, sizeof *e);
  e->hb_addr = hb_addr;
  if (hb_addr >= 0) e->hb_symbol = strdup(cfg->heartbeat_symbol);
  e->elf_path = cfg->elf_path ? strdup(cfg->elf_path) : NULL; /* NULL: erased */
  e->raise_on_reset = cfg->raise_on_reset;
  e->log_level = cfg->log_level;
  qe_bridge_init(e);
  e->bridge.reset_on_open = cfg->reset_on_open;
  if (cfg->elf_path && elf_read_firmware(cfg->elf_path, &e->fw)) {
    qe_set_error(e, "simavr could not load %s", cfg->elf_path);
    goto fail;
  }
  if (e->fw.mmcu[0] && strcmp(e->fw.mmcu, QE_MCU)) {
    qe_set_error(e, "%s declares MCU %s in its .mmcu section; the board is an %s", cfg->elf_path,
                 e->fw.mmcu, QE_MCU);
    goto fail;
  }

  avr_t *avr = e->avr = avr_make_mcu_by_name(QE_MCU);
  if (!avr) {
    qe_set_error(e, "this simavr has no %s core", QE_MCU);
    goto fail;
  }
  avr->frequency = QE_F_CPU;
  avr->custom.data = e;
  avr_init(avr);
  if (cfg->elf_path) avr_load_firmware(avr, &e->fw);
  /* The ELF sets the clock only through a .mmcu section; the board's crystal is 16 MHz. */
  avr->frequency = QE_F_CPU;
  avr->sleep = sleep_cb;
  e->core_reset = avr->reset;
  avr->reset = core_reset;
  qe_on_reset(e, no_level_polling, NULL);
  no_level_polling(e, NULL);

  if ((cfg->bootloader_hex && qe_boot_init(e, cfg->bootloader_hex)) || qe_uart_init(e) ||
      qe_motors_init(e, cfg->motor_outputs) || qe_ppm_init(e, cfg) ||
      qe_eeprom_init(e, cfg->eeprom_path) ||
      (cfg->vcd_path && qe_vcd_init(e, cfg->vcd_path, cfg->vcd_signals)) ||
      (cfg->gdb_port && qe_gdb_init(e, cfg->gdb_port)))
    goto fail;
  qe_supervise_init(e, cfg);
  return e;
fail:
  snprintf(err, errlen, "%s", e->err);
  qe_close(e);
  return NULL;
}

void qe_close(qe_t *e) {
  if (!e) return;
  qe_bridge_close(e);
  qe_eeprom_free(e);
  qe_vcd_close(e);
  if (e->avr) {
    avr_terminate(e->avr);
    free(e->avr);
  }
  qe_uart_free(e);
  free_firmware(&e->fw);
  qe_profile_free(e);
  free(e->elf_path);
  free(e->hb_symbol);
  free(e);
}

uint64_t qe_cycle(const qe_t *e) { return e->avr->cycle; }

uint32_t qe_frequency(const qe_t *e) { return e->avr->frequency; }

/* A sleeping core jumps to the next cycle timer; without a timer at the target it would overshoot
 * by up to ~1750 cycles. Past the target the timer repeats every cycle: a core that falls asleep
 * in the instruction that reaches the target must not jump to the timer after it. */
static avr_cycle_count_t boundary_cb(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr;
  (void)param;
  return when + 1;
}

/* A reset cancels every timer, so this is re-armed after one. */
static void arm_boundary(qe_t *e, uint64_t target) {
  if (target > e->avr->cycle)
    avr_cycle_timer_register(e->avr, target - e->avr->cycle, boundary_cb, e);
}

/* simavr's plain run step (avr_callback_run_raw: one instruction, the due cycle timers, a
 * sleep to the next timer, pending interrupts) with the timer pool's head tested inline: on
 * most instructions no timer is due, and then avr_cycle_timer_process() only sets
 * run_cycle_count to its limit, which stays 1 (a larger one would let avr_run_one() run
 * several instructions between the loop's checks). The same steps in the same order, and no
 * call into the library per instruction but avr_run_one(): a fifth to a quarter less wall time
 * per emulated cycle (bench/bench_closed_loop.py). Not under GDB, whose run step checks
 * breakpoints. */
static int lean_run(avr_t *avr) {
  avr_flashaddr_t new_pc = avr->pc;
  if (avr->state == cpu_Running) new_pc = avr_run_one(avr);
  avr_cycle_timer_slot_p next = avr->cycle_timers.timer;
  avr_cycle_count_t sleep =
      next && next->when > avr->cycle ? next->when - avr->cycle : avr_cycle_timer_process(avr);
  avr->pc = new_pc;
  if (!qe_sleep_step(avr, sleep)) return avr->state;
  if ((avr->state == cpu_Running || avr->state == cpu_Sleeping) && avr->interrupt_state)
    avr_service_interrupts(avr);
  return avr->state;
}

/* Inlined once per run function, so the profiler costs nothing per instruction when it is off. */
static inline __attribute__((always_inline)) void run_loop(qe_t *e, uint64_t target,
                                                           int (*run)(avr_t *)) {
  avr_t *avr = e->avr;
  while (avr->cycle < target) {
    int state = run(avr);
    /* pc 0 outside a reset is a jump through a NULL pointer or off the end of the code */
    if (__builtin_expect(
            e->event || avr->pc == 0 || (state != cpu_Running && state != cpu_Sleeping), 0)) {
      if (qe_supervise(e, state)) break;
      arm_boundary(e, target);
    }
  }
}

int qe_run_to(qe_t *e, uint64_t target) {
  if (e->fault.kind) return QE_FAULT;
  double t0 = qe_wall_now();
  if (target > e->target) e->target = target;
  arm_boundary(e, target);
  if (qe_profiling(e))
    run_loop(e, target, qe_profiled_run);
  else if (e->avr->run == avr_callback_run_raw && e->avr->run_cycle_limit == 1)
    run_loop(e, target, lean_run);
  else
    run_loop(e, target, avr_run);
  avr_cycle_timer_cancel(e->avr, boundary_cb, e);
  int rc = qe_eeprom_sync(e);
  e->wall_s += qe_wall_now() - t0;
  if (rc) return QE_ERROR;
  return e->fault.kind ? QE_FAULT : QE_OK;
}

/* Steps lie on a grid of targets, so an instruction that ends past one target does not shift
 * the next. */
int qe_step(qe_t *e, uint64_t cycles) { return qe_run_to(e, e->target + cycles); }

int qe_step_io(qe_t *e, uint64_t cycles, int port, const uint8_t *data, size_t len,
               double motors_us[QE_MOTORS]) {
  if (len && qe_uart_write(e, port, data, len)) return QE_ERROR;
  int rc = qe_step(e, cycles);
  qe_motors_us(e, motors_us);
  return rc;
}

void qe_get_stats(const qe_t *e, qe_stats_t *s) {
  memset(s, 0, sizeof *s);
  s->cycles = e->avr->cycle;
  s->sleep_cycles = e->sleep_cycles;
  s->resets = e->resets;
  s->wall_s = e->wall_s;
  s->heartbeat_addr = e->hb_addr;
  if (e->hb_addr >= 0) s->heartbeat = qe_read_u32(e->avr, e->hb_addr);
  for (int i = 0; i < QE_UARTS; i++) {
    s->uart[i] = e->uart[i].st;
    s->uart[i].queued = e->uart[i].rx.len;
  }
  s->mpu6050_reads = e->mpu.reads;
  s->ms5611_conversions = e->baro.conversions;
  s->ppm_frames = e->ppm.frames;
  s->ppm_late_max = e->ppm.late_max;
}
