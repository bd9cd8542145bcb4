/*
 * Supervision. simavr reports little on its own: a stack overflow ends in cpu_Crashed and
 * cli+sleep in cpu_Done, but an invalid opcode is only logged, a watchdog reset or a jump to 0
 * silently reboots, and a firmware stuck with interrupts off runs forever. So: a logger hook,
 * reset counting, and a heartbeat: the firmware's 1 kHz tick counter in RAM must advance.
 */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "qe_internal.h"

#define QE_MCUSR 0x54 /* reset flags: PORF EXTRF BORF WDRF */
#define QE_WDRF (1 << 3)

void qe_fault_set(qe_t *e, int kind, uint32_t pc, const char *fmt, ...) {
  e->fault.kind = kind;
  e->fault.pc = pc;
  e->fault.cycle = e->avr->cycle;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(e->fault.message, sizeof e->fault.message, fmt, ap);
  va_end(ap);
}

int qe_get_fault(qe_t *e, qe_fault_t *f) {
  *f = e->fault;
  if (e->fault.kind == QE_FAULT_RESET) e->fault.kind = QE_FAULT_NONE;
  return f->kind;
}

/* simavr colours its errors; drop the escapes and the trailing newline. */
static void clean(char *s) {
  char *d = s;
  for (char *p = s; *p; p++) {
    if (*p == '\033') {
      while (*p && *p != 'm') p++;
      if (!*p) break;
    } else {
      *d++ = *p;
    }
  }
  while (d > s && (d[-1] == '\n' || d[-1] == ' ')) d--;
  *d = 0;
}

/* simavr logs through one process-wide hook; the emulator is found from the core. */
static void logger(avr_t *avr, const int level, const char *fmt, va_list ap) {
  qe_t *e = qe_of(avr);
  int threshold = e ? e->log_level : LOG_ERROR;
  if (level > LOG_ERROR && level > threshold)
    return; /* traces run per instruction in polled firmware: stay cheap */
  char msg[QE_MSG_LEN];
  vsnprintf(msg, sizeof msg, fmt, ap);
  clean(msg);
  if (!strcmp(msg, "avr_sadly_crashed")) return; /* says nothing the preceding error did not */
  if (level <= threshold) fprintf(stderr, "simavr: %s\n", msg);
  if (!e || level != LOG_ERROR) return;
  if (!strncmp(msg, "UART", 4) && strstr(msg, "RX buffer overrun")) {
    int port = msg[4] - '0';
    if (port >= 0 && port < QE_UARTS) e->uart[port].st.dropped++;
    return;
  }
  if (strstr(msg, "Invalid Opcode")) e->event |= QE_EV_OPCODE;
  snprintf(e->last_error, sizeof e->last_error, "%s", msg);
  e->last_error_pc = avr->pc;
}

static avr_cycle_count_t heartbeat_cb(avr_t *avr, avr_cycle_count_t when, void *param) {
  qe_t *e = param;
  uint32_t v = qe_read_u32(avr, e->hb_addr);
  if (v != e->hb_last) {
    e->hb_last = v;
    e->hb_changed = when;
    e->hb_started = 1;
  } else if (when - e->hb_changed >= (e->hb_started ? e->hb_window : e->hb_boot)) {
    e->event |= QE_EV_HANG;
  }
  return when + e->hb_period;
}

static void heartbeat_restart(qe_t *e, void *param) {
  (void)param;
  e->hb_last = qe_read_u32(e->avr, e->hb_addr);
  e->hb_changed = e->avr->cycle;
  e->hb_started = 0;
  avr_cycle_timer_register(e->avr, e->hb_period, heartbeat_cb, e);
}

void qe_logger_install(void) { avr_global_logger_set(logger); }

void qe_supervise_init(qe_t *e, const qe_config_t *cfg) {
  if (e->hb_addr < 0 || cfg->heartbeat_ms <= 0) return;
  uint64_t per_ms = e->avr->frequency / 1000;
  e->hb_window = cfg->heartbeat_ms * per_ms;
  e->hb_boot = cfg->boot_ms > cfg->heartbeat_ms ? cfg->boot_ms * per_ms : e->hb_window;
  /* four looks per window: a hang is reported at most a quarter window late */
  e->hb_period = e->hb_window / 4 ? e->hb_window / 4 : 1;
  qe_on_reset(e, heartbeat_restart, NULL);
  heartbeat_restart(e, NULL);
}

static void count_reset(qe_t *e, const char *cause) {
  e->resets++;
  if (e->raise_on_reset) qe_fault_set(e, QE_FAULT_RESET, e->avr->pc, "%s", cause);
}

int qe_supervise(qe_t *e, int state) {
  avr_t *avr = e->avr;
  unsigned ev = e->event;
  e->event = 0;
  if (ev & QE_EV_RESET) {
    qe_run_reset_hooks(e);
    count_reset(e, avr->data[QE_MCUSR] & QE_WDRF ? "watchdog reset" : "reset");
  } else if (avr->pc == 0 && e->boot_pc) {
    /* the bootloader starting the application: the hand-over, not a fault */
    if (e->hb_period) heartbeat_restart(e, NULL);
  } else if (avr->pc == 0 && (state == cpu_Running || state == cpu_Sleeping)) {
    /* not a reset: peripherals keep running, only the heartbeat gets its boot window */
    if (e->hb_period) heartbeat_restart(e, NULL);
    count_reset(e, "jump to address 0 (NULL function pointer or erased flash)");
  }

  if (state == cpu_Crashed) {
    qe_fault_set(e, QE_FAULT_CRASH, e->last_error[0] ? e->last_error_pc : avr->pc, "%s",
                 e->last_error[0] ? e->last_error : "simavr stopped the core");
  } else if (state == cpu_Done) {
    qe_fault_set(e, QE_FAULT_DONE, avr->pc,
                 "sleep with interrupts disabled: the core can never wake");
  } else if (state != cpu_Running && state != cpu_Sleeping && !avr->gdb) {
    qe_fault_set(e, QE_FAULT_CRASH, avr->pc, "core left the running state (%d)", state);
  } else if (ev & QE_EV_OPCODE) {
    qe_fault_set(e, QE_FAULT_OPCODE, e->last_error_pc, "%s", e->last_error);
  } else if (ev & QE_EV_HANG) {
    qe_fault_set(e, QE_FAULT_HANG, avr->pc, "%s stuck at %u for %.1f ms (window %.1f ms)",
                 e->hb_symbol, e->hb_last, (avr->cycle - e->hb_changed) * 1e3 / avr->frequency,
                 (e->hb_started ? e->hb_window : e->hb_boot) * 1e3 / avr->frequency);
  }
  return e->fault.kind != QE_FAULT_NONE;
}
