/*
 * MS5611-01BA barometer on TWI 0, as MultiWii's MS561101BA driver talks to it (CRIUS AIOP-class
 * boards carry it beside the MPU-6050): the chip's command set, its conversion timing and its
 * calibration PROM.
 *
 * Commands (one byte after SLA+W): RESET 0x1E; CONVERT D1 (pressure) 0x40 + 2k or D2
 * (temperature) 0x50 + 2k for OSR 256 << k, k = 0..4; ADC READ 0x00, after which SLA+R reads
 * the 24-bit result, MSB first; PROM READ 0xA0 + 2i, after which SLA+R reads word i, MSB first.
 * As in the datasheet, the ADC reads 0 when no conversion has completed since the last read,
 * and an ADC READ during a conversion reads 0 and spoils that conversion's result (it too
 * reads 0). A conversion takes the datasheet's maximum time for its OSR, counted on simavr's
 * cycle timers, and samples the host's values when it ends.
 *
 * The raw values are the datasheet's first- and second-order compensation run backwards on the
 * PROM's coefficients: D2 is the value whose compensated TEMP is nearest the host's temperature,
 * then D1 the value whose compensated P (taken before the datasheet's final 2^-15 truncation, so
 * finer than 1 Pa) is nearest the host's pressure at that D2. Both are monotonic in the raw
 * value, so a bisection over the 24-bit range finds them exactly.
 *
 * Bus handling follows mpu6050.c: a START naming another address deselects this chip without a
 * reply, so the two share the bus. The chip has its own supply: an AVR reset leaves it as it is.
 */
#include <math.h>
#include <string.h>

#include <avr_twi.h>

#include "qe_internal.h"

enum {
  CMD_ADC_READ = 0x00,
  CMD_RESET = 0x1e,
  CMD_CONVERT_D1 = 0x40,
  CMD_CONVERT_D2 = 0x50,
  CMD_PROM_READ = 0xa0,
};

/* PROM: word 0 factory data, 1..6 the coefficients C1..C6 (the datasheet's worked example),
 * word 7 a serial code with the CRC-4 in its low nibble (filled in at attach). Another part's
 * PROM can be set with qe_ms5611_prom_set. */
static const uint16_t prom_words[QE_MS5611_PROM] = {
    0x0070, 40127, 36924, 23317, 23282, 33464, 28312, 0x5a30,
};

/* Maximum conversion time per OSR 256..4096 (datasheet), microseconds. */
static const uint32_t conversion_us[5] = {600, 1170, 2280, 4540, 9040};

/* AN520's CRC-4 over the eight PROM words, word 7's CRC nibble taken as zero. */
static uint8_t crc4(const uint16_t prom[QE_MS5611_PROM]) {
  uint16_t rem = 0;
  for (int i = 0; i < 2 * QE_MS5611_PROM; i++) {
    uint16_t w = i / 2 == 7 ? prom[7] & 0xff00 : prom[i / 2];
    rem ^= i & 1 ? w & 0xff : w >> 8;
    for (int b = 0; b < 8; b++)
      rem = rem & 0x8000 ? (uint16_t)(rem << 1) ^ 0x3000 : (uint16_t)(rem << 1);
  }
  return rem >> 12 & 0xf;
}

/* The datasheet's compensation: TEMP in 0.01 deg C and P * 2^15 in 0.01 mbar (Pa), with the
 * second-order terms below 20 deg C. */
static void compensate(const uint16_t *c, uint32_t d1, uint32_t d2, int64_t *temp, int64_t *p_q15) {
  int64_t dt = (int64_t)d2 - ((int64_t)c[5] << 8);
  int64_t t = 2000 + ((dt * c[6]) >> 23);
  int64_t off = ((int64_t)c[2] << 16) + ((c[4] * dt) >> 7);
  int64_t sens = ((int64_t)c[1] << 15) + ((c[3] * dt) >> 8);
  if (t < 2000) {
    int64_t t2 = (dt * dt) >> 31, d = t - 2000;
    int64_t off2 = 5 * d * d / 2, sens2 = 5 * d * d / 4;
    if (t < -1500) {
      int64_t e = t + 1500;
      off2 += 7 * e * e;
      sens2 += 11 * e * e / 2;
    }
    t -= t2;
    off -= off2;
    sens -= sens2;
  }
  *temp = t;
  *p_q15 = ((int64_t)d1 * sens >> 21) - off;
}

/* The 24-bit raw value x whose f(x) is nearest target, f increasing in x. */
static uint32_t invert(const uint16_t *c, int which, uint32_t other, int64_t target) {
  uint32_t lo = 0, hi = (1u << 24) - 1;
  while (lo < hi) { /* the least x with f(x) >= target */
    uint32_t mid = lo + (hi - lo) / 2;
    int64_t t, p;
    if (which == 1)
      compensate(c, mid, other, &t, &p);
    else
      compensate(c, 0, mid, &t, &p);
    if ((which == 1 ? p : t) >= target)
      hi = mid;
    else
      lo = mid + 1;
  }
  if (lo > 0) {
    int64_t t0, p0, t1, p1;
    if (which == 1) {
      compensate(c, lo - 1, other, &t0, &p0);
      compensate(c, lo, other, &t1, &p1);
    } else {
      compensate(c, 0, lo - 1, &t0, &p0);
      compensate(c, 0, lo, &t1, &p1);
    }
    int64_t below = which == 1 ? p0 : t0, at = which == 1 ? p1 : t1;
    if (target - below < at - target) lo--;
  }
  return lo;
}

static uint32_t raw_value(qe_ms5611_t *b, int pressure) {
  const uint16_t *c = b->prom;
  uint32_t d2 = invert(c, 2, 0, llround(b->temp_c * 100.0));
  if (!pressure) return d2;
  return invert(c, 1, d2, llround(b->pressure_pa * 32768.0));
}

static avr_cycle_count_t conversion_done(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr;
  (void)when;
  qe_ms5611_t *b = param;
  b->converting = 0;
  b->adc = b->spoiled ? 0 : raw_value(b, b->kind == CMD_CONVERT_D1);
  b->spoiled = 0;
  b->conversions++;
  return 0;
}

static void command(qe_ms5611_t *b, uint8_t cmd) {
  avr_t *avr = b->avr;
  if (cmd == CMD_RESET) {
    avr_cycle_timer_cancel(avr, conversion_done, b);
    b->converting = b->spoiled = 0;
    b->adc = 0;
    b->out_len = 0;
  } else if (cmd == CMD_ADC_READ) {
    /* the result is handed out once; during a conversion it is 0 and the conversion spoilt */
    uint32_t v = b->converting ? 0 : b->adc;
    if (b->converting) b->spoiled = 1;
    b->adc = 0;
    b->out[0] = v >> 16;
    b->out[1] = v >> 8;
    b->out[2] = v;
    b->out_len = 3;
  } else if (cmd >= CMD_PROM_READ && cmd <= CMD_PROM_READ + 2 * (QE_MS5611_PROM - 1) &&
             !(cmd & 1)) {
    uint16_t w = b->prom[(cmd - CMD_PROM_READ) / 2];
    b->out[0] = w >> 8;
    b->out[1] = w & 0xff;
    b->out_len = 2;
  } else if ((cmd & 0xe0) == CMD_CONVERT_D1 && (cmd & 0x0f) <= 8 && !(cmd & 1) && !b->converting) {
    /* a conversion command during a conversion is ignored */
    b->kind = cmd & 0xf0;
    b->converting = 1;
    b->spoiled = 0;
    b->end = avr->cycle + (uint64_t)conversion_us[(cmd & 0x0f) / 2] * avr->frequency / 1000000;
    avr_cycle_timer_register(avr, b->end - avr->cycle, conversion_done, b);
  }
  b->out_pos = 0;
}

static void reply(qe_ms5611_t *b, uint8_t msg, uint8_t sla, uint8_t data) {
  avr_raise_irq(b->twi + TWI_IRQ_INPUT, avr_twi_irq_msg(msg, sla, data));
}

static void twi_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  qe_ms5611_t *b = param;
  avr_twi_msg_irq_t v = {.u.v = value};
  uint8_t msg = v.u.twi.msg, sla = v.u.twi.addr;
  if (msg & TWI_COND_START) {
    b->selected = sla >> 1 == b->addr;
    if (b->selected) reply(b, TWI_COND_ACK, sla, 1);
  } else if (msg & TWI_COND_STOP) {
    b->selected = 0;
  } else if (!b->selected) {
    return;
  } else if (msg & TWI_COND_WRITE) {
    command(b, v.u.twi.data);
    reply(b, TWI_COND_ACK, sla, 1);
  } else if (msg & TWI_COND_READ) {
    /* past the answer's end the chip shifts out zeros */
    reply(b, TWI_COND_READ, sla, b->out_pos < b->out_len ? b->out[b->out_pos] : 0);
    b->out_pos++;
  }
}

/* simavr cancels every cycle timer on an AVR reset; the chip's conversion goes on regardless. */
static void ms5611_reset(qe_t *e, void *param) {
  (void)param;
  qe_ms5611_t *b = &e->baro;
  if (!b->converting) return;
  if (b->end > e->avr->cycle)
    avr_cycle_timer_register(e->avr, b->end - e->avr->cycle, conversion_done, b);
  else
    conversion_done(e->avr, b->end, b);
}

int qe_ms5611_attach(qe_t *e, int addr) {
  qe_ms5611_t *b = &e->baro;
  if (addr != 0x76 && addr != 0x77) {
    qe_set_error(e,
                 "MS5611 address 0x%02x is not one the chip has "
                 "(0x77 with CSB low, 0x76 with CSB high)",
                 addr);
    return QE_ERROR;
  }
  if (b->addr) {
    qe_set_error(e, "an MS5611 is already attached at 0x%02x", b->addr);
    return QE_ERROR;
  }
  if (e->mpu.addr == addr) {
    qe_set_error(e, "the MPU-6050 already answers at 0x%02x", addr);
    return QE_ERROR;
  }
  b->twi = avr_io_getirq(e->avr, AVR_IOCTL_TWI_GETIRQ(0), 0);
  if (!b->twi) {
    qe_set_error(e, "simavr's atmega2560 has no TWI 0");
    return QE_ERROR;
  }
  b->avr = e->avr;
  memcpy(b->prom, prom_words, sizeof b->prom);
  b->prom[7] = (b->prom[7] & 0xfff0) | crc4(b->prom);
  /* until the host says otherwise: the standard atmosphere at sea level, 25 deg C */
  b->pressure_pa = 101325.0;
  b->temp_c = 25.0;
  b->addr = addr;
  avr_irq_register_notify(b->twi + TWI_IRQ_OUTPUT, twi_cb, b);
  qe_on_reset(e, ms5611_reset, NULL);
  return QE_OK;
}

int qe_ms5611_set(qe_t *e, double pressure_pa, double temp_c) {
  qe_ms5611_t *b = &e->baro;
  if (!b->addr) {
    qe_set_error(e, "no MS5611 attached");
    return QE_ERROR;
  }
  /* the datasheet's operating ranges: 10..1200 mbar, -40..85 deg C */
  if (!(pressure_pa >= 1000.0 && pressure_pa <= 120000.0)) {
    qe_set_error(e, "MS5611 pressure %g Pa is outside the chip's 1000..120000 Pa", pressure_pa);
    return QE_ERROR;
  }
  if (!(temp_c >= -40.0 && temp_c <= 85.0)) {
    qe_set_error(e, "MS5611 temperature %g deg C is outside the chip's -40..85 deg C", temp_c);
    return QE_ERROR;
  }
  b->pressure_pa = pressure_pa;
  b->temp_c = temp_c;
  return QE_OK;
}

int qe_ms5611_prom_set(qe_t *e, const uint16_t prom[QE_MS5611_PROM]) {
  qe_ms5611_t *b = &e->baro;
  if (!b->addr) {
    qe_set_error(e, "no MS5611 attached");
    return QE_ERROR;
  }
  /* C1..C6 must keep the compensation monotonic in D1 and D2, as a real part's do */
  for (int i = 1; i <= 6; i++) {
    if (!prom[i]) {
      qe_set_error(e, "MS5611 PROM word %d (C%d) is 0: no part has that", i, i);
      return QE_ERROR;
    }
  }
  memcpy(b->prom, prom, sizeof b->prom);
  return QE_OK;
}
