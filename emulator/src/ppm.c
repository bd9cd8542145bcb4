/*
 * RC receiver: a PPM sum signal on one port pin (protocol.toml [rc]: PL1, Timer5's input capture
 * pin ICP5). Idle high; each channel starts with a low mark, a channel's value is the time between
 * its falling edge and the next one, a ninth mark ends the last channel, and a long high gap ends
 * the frame. One cycle timer walks the frame's edges at their exact cycles (simavr runs it at most
 * one instruction late; the capture is taken at the edge's own cycle). New channel values take
 * effect at the next frame, as in a receiver.
 */
#include <string.h>

#include <avr_ioport.h>

#include "qe_internal.h"

static uint64_t cycles(const qe_t *e, uint32_t us) {
  return (uint64_t)us * e->avr->frequency / 1000000;
}

static void drive(qe_t *e, int level) {
  qe_ppm_t *p = &e->ppm;
  /* A firmware write to the port's PORT or DDR register re-raises each input pin from its
   * pull-up unless the pin has an external level: that level must be the driven one. */
  avr_ioport_external_t ext = {.name = p->port, .mask = 1 << p->bit, .value = level << p->bit};
  avr_ioctl(e->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(p->port), &ext);
  p->level = level;
  avr_raise_irq(p->pin, level);
}

/* Edge times of the frame about to start, from the latest channel values. */
static void latch(qe_t *e) {
  qe_ppm_t *p = &e->ppm;
  uint64_t t = 0;
  for (int c = 0; c <= QE_PPM_CHANNELS; c++) {
    p->edge[2 * c] = t;
    p->edge[2 * c + 1] = t + p->mark;
    if (c < QE_PPM_CHANNELS) t += cycles(e, p->us[c]);
  }
  /* channels too long for the frame stretch it: the sync gap must stay recognisable */
  p->period = t + p->gap > p->frame ? t + p->gap : p->frame;
}

static avr_cycle_count_t edge_cb(avr_t *avr, avr_cycle_count_t when, void *param) {
  qe_t *e = param;
  qe_ppm_t *p = &e->ppm;
  if (avr->cycle - when > p->late_max) p->late_max = avr->cycle - when;
  /* Input capture latches the timer at the edge itself, as the hardware does, not at the end
   * of the instruction that was running: the pin changes with the clock set back to `when`,
   * so a pulse width never depends on the firmware's instruction mix. */
  avr_cycle_count_t now = avr->cycle;
  avr->cycle = when;
  drive(e, p->next & 1); /* even edges fall, odd ones rise */
  avr->cycle = now;
  if (++p->next == QE_PPM_EDGES) {
    p->frames++;
    p->start += p->period;
    p->next = 0;
    latch(e);
  }
  return p->start + p->edge[p->next];
}

/* The first frame follows a sync gap of idle line, so a decoder locks onto it at once. */
static void start(qe_t *e) {
  qe_ppm_t *p = &e->ppm;
  p->start = e->avr->cycle + p->gap;
  p->next = 0;
  latch(e);
  avr_cycle_timer_register(e->avr, p->gap, edge_cb, e);
}

/* A reset cancels the edge timer and zeroes PINx, while the pin IRQ, which filters repeats,
 * still holds the driven level: put the level back into PINx and restart the signal. */
static void ppm_reset(qe_t *e, void *param) {
  (void)param;
  qe_ppm_t *p = &e->ppm;
  if (!p->driven) return;
  uint8_t *pin = &e->avr->data[p->r_pin];
  *pin = p->level ? *pin | 1 << p->bit : *pin & ~(1 << p->bit);
  if (p->on) {
    drive(e, 1);
    start(e);
  }
}

int qe_ppm_init(qe_t *e, const qe_config_t *cfg) {
  qe_ppm_t *p = &e->ppm;
  const char *s = cfg->ppm_pin ? cfg->ppm_pin : "";
  avr_ioport_t *port = NULL;
  if (s[0] && s[1] >= '0' && s[1] <= '7' && !s[2])
    for (avr_io_t *io = e->avr->io_port; io; io = io->next)
      if (!strcmp(io->kind, "port") && ((avr_ioport_t *)io)->name == s[0])
        port = (avr_ioport_t *)io;
  if (!port) {
    qe_set_error(e,
                 "PPM pin \"%s\": need a port letter and bit of the atmega2560, "
                 "like L1",
                 s);
    return -1;
  }
  if (!cfg->ppm_mark_us || cfg->ppm_sync_min_us >= cfg->ppm_frame_us) {
    qe_set_error(e, "PPM format: frame %u us, mark %u us, sync %u us is not a signal",
                 cfg->ppm_frame_us, cfg->ppm_mark_us, cfg->ppm_sync_min_us);
    return -1;
  }
  p->port = s[0];
  p->bit = s[1] - '0';
  p->r_pin = port->r_pin;
  p->pin = avr_io_getirq(e->avr, AVR_IOCTL_IOPORT_GETIRQ(p->port), IOPORT_IRQ_PIN0 + p->bit);
  p->mark_us = cfg->ppm_mark_us;
  p->mark = cycles(e, cfg->ppm_mark_us);
  p->frame = cycles(e, cfg->ppm_frame_us);
  /* falling edge to falling edge, longer than the decoder's sync_min by the mark */
  p->gap = cycles(e, cfg->ppm_sync_min_us + cfg->ppm_mark_us);
  qe_on_reset(e, ppm_reset, NULL);
  return 0;
}

int qe_ppm_set(qe_t *e, const uint16_t us[QE_PPM_CHANNELS]) {
  qe_ppm_t *p = &e->ppm;
  for (int c = 0; c < QE_PPM_CHANNELS; c++) {
    if (us[c] <= p->mark_us) {
      qe_set_error(e, "PPM channel %d: %u us is not longer than the %u us mark", c + 1, us[c],
                   p->mark_us);
      return QE_ERROR;
    }
  }
  memcpy(p->us, us, sizeof p->us);
  p->have_values = 1;
  return QE_OK;
}

int qe_ppm_enable(qe_t *e, int on) {
  qe_ppm_t *p = &e->ppm;
  if (on && !p->have_values) {
    qe_set_error(e, "no PPM channel values yet: call qe_ppm_set first");
    return QE_ERROR;
  }
  if (!on == !p->on) return QE_OK;
  p->on = on;
  p->driven = 1;
  if (on) {
    drive(e, 1);
    start(e);
  } else {
    /* signal loss: the line stays idle high */
    avr_cycle_timer_cancel(e->avr, edge_cb, e);
    drive(e, 1);
  }
  return QE_OK;
}
