/*
 * The battery on an analog pin: the flight battery through the board's resistor divider. Its
 * voltage sags with the motor load (the pack's internal resistance), so each conversion the
 * firmware starts samples the pin from the motors' pulse widths at that moment.
 */
#include <avr_adc.h>

#include "qe_internal.h"

#define QE_AVCC_MV 5000 /* the Mega's ADC reference: AVCC on the 5 V rail */
#define QE_ADC_CHANNELS 16
#define QE_ESC_MIN_US 1000.0
#define QE_ESC_SPAN_US 1000.0

/* Mean throttle of the four motors, 0..1, from their pulse widths. */
static double load(qe_t *e) {
  double us[QE_MOTORS], sum = 0;
  qe_motors_us(e, us);
  for (int i = 0; i < QE_MOTORS; i++) {
    double t = (us[i] - QE_ESC_MIN_US) / QE_ESC_SPAN_US;
    sum += t < 0 ? 0 : t > 1 ? 1 : t;
  }
  return sum / QE_MOTORS;
}

/* simavr raises this as a conversion starts; the value given now is the one converted. */
static void trigger_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  qe_t *e = param;
  qe_battery_t *b = &e->battery;
  /* simavr packs the mux into the value the same way */
  union {
    avr_adc_mux_t mux;
    uint32_t v;
  } m = {.mux = {0}};
  m.v = value;
  if (m.mux.kind != ADC_MUX_SINGLE || (int)m.mux.src != b->channel) return;
  double volts = b->volts - b->sag_v * load(e);
  double mv = volts > 0 ? volts / b->divider * 1000.0 : 0;
  avr_raise_irq(b->adc + ADC_IRQ_ADC0 + b->channel, (uint32_t)(mv + 0.5));
}

int qe_battery_set(qe_t *e, int channel, double divider, double volts, double sag_v) {
  if (channel < 0 || channel >= QE_ADC_CHANNELS || !(divider >= 1) || !(volts >= 0) ||
      !(sag_v >= 0)) {
    qe_set_error(e,
                 "battery: channel 0-15, divider >= 1 and volts, sag >= 0 (got %d, %g, "
                 "%g, %g)",
                 channel, divider, volts, sag_v);
    return QE_ERROR;
  }
  qe_battery_t *b = &e->battery;
  if (!b->adc) {
    b->adc = avr_io_getirq(e->avr, AVR_IOCTL_ADC_GETIRQ, 0);
    if (!b->adc) {
      qe_set_error(e, "simavr's atmega2560 has no ADC");
      return QE_ERROR;
    }
    if (!e->avr->avcc) e->avr->avcc = QE_AVCC_MV;
    avr_irq_register_notify(b->adc + ADC_IRQ_OUT_TRIGGER, trigger_cb, e);
  }
  b->channel = channel;
  b->divider = divider;
  b->volts = volts;
  b->sag_v = sag_v;
  return QE_OK;
}
