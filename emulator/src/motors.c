/*
 * Motor readout. The ESC pulse widths come from the timer registers, not from pin edges: simavr
 * has no OCR double buffering, so edges glitch when an OCR write crosses TCNT, while the registers
 * always hold what the hardware would produce. Edge capture exists to validate this readout.
 */
#include <string.h>

#include <avr_timer.h>

#include "qe_internal.h"

/* ATmega2560 16-bit timers: TCCRnA at base, TCCRnB +1, ICRn +6, OCRnA/B/C +8/+10/+12. */
static const struct {
  char name;
  uint16_t base, ddr; /* ddr: the data-direction register of the OCnA/B/C pins */
  uint8_t pin_a;      /* bit of OCnA; B and C follow */
} timers[] = {
    {'1', 0x80, 0x24, 5},   /* PB5-7 */
    {'3', 0x90, 0x2d, 3},   /* PE3-5 */
    {'4', 0xa0, 0x101, 3},  /* PH3-5 */
    {'5', 0x120, 0x10a, 3}, /* PL3-5 */
};

static const uint16_t prescale[8] = {0, 1, 8, 64, 256, 1024, 0, 0}; /* 6, 7: external */

#define QE_FAST_PWM_ICR 14

/*
 * simavr 1.6 timers hook only the low byte of OCRnx ("the low address is always the trigger") and,
 * in fast PWM, reconfigure only if the 16-bit value differs from the one read *after* the high
 * byte was already stored: a change of the high byte alone never reaches the compare unit, and
 * ICRn writes reach it only at the next reconfiguration. The pins then keep a stale width while
 * the registers are right. Fix: on a change of OCRnxH or ICRn, make the timer reconfigure through
 * its OCRnAL hook, presenting it a changed low byte so the hook acts.
 */
static void timer16_write(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
  uint16_t ocra = (uintptr_t)param;
  if (avr->data[addr] == v) return;
  avr_core_watch_write(avr, addr, v);
  uint8_t low = avr->data[ocra];
  avr_io_addr_t io = AVR_DATA_TO_IO(ocra);
  avr->data[ocra] = low ^ 1;
  avr->io[io].w.c(avr, ocra, low, avr->io[io].w.param);
}

static void fix_timer16_writes(qe_t *e) {
  for (size_t t = 0; t < sizeof timers / sizeof timers[0]; t++) {
    uint16_t b = timers[t].base;
    const uint16_t regs[] = {b + 6, b + 7, b + 9, b + 11, b + 13}; /* ICR L/H, OCR H */
    if (!e->avr->io[AVR_DATA_TO_IO(b + 8)].w.c) continue;
    for (size_t i = 0; i < sizeof regs / sizeof regs[0]; i++)
      if (!e->avr->io[AVR_DATA_TO_IO(regs[i])].w.c)
        avr_register_io_write(e->avr, regs[i], timer16_write, (void *)(uintptr_t)(b + 8));
  }
}

int qe_motors_init(qe_t *e, const char *outputs) {
  fix_timer16_writes(e);
  const char *p = outputs;
  for (int m = 0; m < QE_MOTORS; m++) {
    size_t t = 0;
    while (t < sizeof timers / sizeof timers[0] && timers[t].name != p[0]) t++;
    int ch = p[1] - 'A';
    if (t == sizeof timers / sizeof timers[0] || ch < 0 || ch > 2 ||
        p[2] != (m == QE_MOTORS - 1 ? 0 : ',')) {
      qe_set_error(e,
                   "motor outputs \"%s\": need %d timer outputs like 3C,3A,4A,3B "
                   "(timers 1, 3, 4, 5; channels A-C)",
                   outputs, QE_MOTORS);
      return -1;
    }
    qe_motor_t *mo = &e->motor[m];
    mo->avr = e->avr;
    mo->tccra = timers[t].base;
    mo->tccrb = timers[t].base + 1;
    mo->icr = timers[t].base + 6;
    mo->ocr = timers[t].base + 8 + 2 * ch;
    mo->com_shift = 6 - 2 * ch;
    mo->ddr = timers[t].ddr;
    mo->ddr_bit = timers[t].pin_a + ch;
    mo->pin =
        avr_io_getirq(e->avr, AVR_IOCTL_TIMER_GETIRQ(timers[t].name), TIMER_IRQ_OUT_COMP + ch);
    p += 3;
  }
  return 0;
}

void qe_motors_us(const qe_t *e, double us[QE_MOTORS]) {
  const avr_t *avr = e->avr;
  const uint8_t *d = avr->data;
  for (int m = 0; m < QE_MOTORS; m++) {
    const qe_motor_t *mo = &e->motor[m];
    uint8_t a = d[mo->tccra], b = d[mo->tccrb];
    int wgm = ((b >> 1) & 0xc) | (a & 3);
    int com = (a >> mo->com_shift) & 3;
    unsigned div = prescale[b & 7];
    us[m] = 0;
    /* only mode 14 is modelled exactly by simavr 1.6 (phase-correct modes emit nothing) */
    if (wgm != QE_FAST_PWM_ICR || com < 2 || !div || !(d[mo->ddr] & (1 << mo->ddr_bit))) continue;
    unsigned top = qe_read_u16(avr, mo->icr), ocr = qe_read_u16(avr, mo->ocr);
    /* COM 2: high from BOTTOM through the match; COM 3: the complement */
    unsigned ticks = com == 2 ? (ocr < top ? ocr : top) + 1 : (ocr < top ? top - ocr : 0);
    us[m] = ticks * (double)div * 1e6 / avr->frequency;
  }
}

/* Compare IRQs repeat the current level when the timer is reconfigured: count changes only. */
static void edge_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  qe_motor_t *m = param;
  int level = value & 1;
  if (level == m->level) return;
  m->level = level;
  if (level) {
    m->rise = m->avr->cycle;
  } else if (m->rise) {
    m->ring[m->next] = m->avr->cycle - m->rise;
    m->next = (m->next + 1) % QE_EDGE_RING;
    if (m->count < QE_EDGE_RING) m->count++;
  }
}

int qe_edge_capture(qe_t *e, int enable) {
  if (!enable == !e->edge_capture) return QE_OK;
  for (int i = 0; i < QE_MOTORS; i++) {
    qe_motor_t *m = &e->motor[i];
    if (enable) {
      m->level = m->pin->value & 1;
      m->rise = 0;
      m->count = m->next = 0;
      avr_irq_register_notify(m->pin, edge_cb, m);
    } else {
      avr_irq_unregister_notify(m->pin, edge_cb, m);
    }
  }
  e->edge_capture = enable;
  return QE_OK;
}

size_t qe_edge_widths(qe_t *e, int motor, uint32_t *cycles, size_t cap) {
  if (motor < 0 || motor >= QE_MOTORS) return 0;
  qe_motor_t *m = &e->motor[motor];
  size_t n = m->count < cap ? m->count : cap;
  size_t first = (m->next + QE_EDGE_RING - m->count) % QE_EDGE_RING;
  for (size_t i = 0; i < n; i++) cycles[i] = m->ring[(first + i) % QE_EDGE_RING];
  m->count = 0;
  return n;
}
