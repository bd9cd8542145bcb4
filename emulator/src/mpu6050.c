/*
 * MPU-6050 on TWI 0: the register map a flight controller's driver uses, answering the master's
 * bus messages synchronously from simavr's TWI output IRQ. The host sets physical values in the
 * sensor frame; they are scaled by the configured ranges when the master addresses the chip for
 * reading (SLA+R), so every burst is one consistent sample.
 *
 * simavr's TWI messages (avr_twi_msg_irq_t): the master sends START with the SLA+R/W byte, WRITE
 * per written byte, READ per read byte (ACK bit set except on the last), STOP. A slave ACKs with
 * an ACK message (data 1) and answers a READ with a READ message carrying the byte; silence is a
 * NACK. A reply must never carry START or STOP: that resets simavr's TWI.
 *
 * Only the bus interface is modelled: the digital low-pass (CONFIG), the sample rate divider
 * and the FIFO are stored but do nothing, since the host's values are the sample. The chip has
 * its own supply, so an AVR reset leaves it as it is (the firmware re-initialises it).
 */
#include <math.h>
#include <string.h>

#include <avr_twi.h>

#include "qe_internal.h"

enum {
  GYRO_CONFIG = 0x1b,  /* FS_SEL in bits 4:3 */
  ACCEL_CONFIG = 0x1c, /* AFS_SEL in bits 4:3 */
  INT_STATUS = 0x3a,
  ACCEL_XOUT_H = 0x3b, /* accel x, y, z, temperature, gyro x, y, z: big-endian int16 */
  TEMP_OUT_H = 0x41,
  GYRO_XOUT_H = 0x43,
  EXT_SENS_DATA_23 = 0x60,
  PWR_MGMT_1 = 0x6b,
  WHO_AM_I = 0x75,
};

#define PWR_DEVICE_RESET 0x80
#define PWR_SLEEP 0x40
#define WHO_AM_I_VALUE 0x68 /* the chip's fixed identity, whatever its AD0 pin selects */
#define STANDARD_G 9.80665

static const double gyro_lsb_per_dps[4] = {131.0, 65.5, 32.8, 16.4};
static const double accel_lsb_per_g[4] = {16384.0, 8192.0, 4096.0, 2048.0};

static void reset_regs(qe_mpu6050_t *m) {
  memset(m->reg, 0, sizeof m->reg);
  m->reg[PWR_MGMT_1] = PWR_SLEEP;
  m->reg[WHO_AM_I] = WHO_AM_I_VALUE;
}

static void put16(uint8_t *p, double v) {
  v = round(v);
  int16_t x = v >= INT16_MAX ? INT16_MAX : v <= INT16_MIN ? INT16_MIN : (int16_t)v;
  p[0] = (uint16_t)x >> 8;
  p[1] = (uint16_t)x & 0xff;
}

/* An asleep chip does not sample: its data registers keep their last (after reset: zero) values. */
static void snapshot(qe_mpu6050_t *m) {
  m->reads++;
  if (m->reg[PWR_MGMT_1] & PWR_SLEEP) return;
  double g = gyro_lsb_per_dps[m->reg[GYRO_CONFIG] >> 3 & 3] * 180.0 / M_PI;
  double a = accel_lsb_per_g[m->reg[ACCEL_CONFIG] >> 3 & 3] / STANDARD_G;
  for (int i = 0; i < 3; i++) {
    put16(&m->reg[ACCEL_XOUT_H + 2 * i], m->accel[i] * a);
    put16(&m->reg[GYRO_XOUT_H + 2 * i], m->gyro[i] * g);
  }
  put16(&m->reg[TEMP_OUT_H], (m->temp - 36.53) * 340.0); /* datasheet: T = raw / 340 + 36.53 */
}

static void write_reg(qe_mpu6050_t *m, uint8_t v) {
  uint8_t r = m->ptr;
  m->ptr = (r + 1) % QE_MPU_REGS;
  if (r == PWR_MGMT_1 && v & PWR_DEVICE_RESET)
    reset_regs(m);
  else if (r != WHO_AM_I && (r < INT_STATUS || r > EXT_SENS_DATA_23)) /* read-only */
    m->reg[r] = v;
}

static void reply(qe_mpu6050_t *m, uint8_t msg, uint8_t sla, uint8_t data) {
  avr_raise_irq(m->twi + TWI_IRQ_INPUT, avr_twi_irq_msg(msg, sla, data));
}

static void twi_cb(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  qe_mpu6050_t *m = param;
  avr_twi_msg_irq_t v = {.u.v = value};
  uint8_t msg = v.u.twi.msg, sla = v.u.twi.addr;
  if (msg & TWI_COND_START) {
    /* a repeated start is another START: the register pointer survives it */
    m->selected = sla >> 1 == m->addr;
    if (!m->selected) return;
    m->written = 0;
    if (sla & 1) snapshot(m);
    reply(m, TWI_COND_ACK, sla, 1);
  } else if (msg & TWI_COND_STOP) {
    m->selected = 0;
  } else if (!m->selected) {
    return;
  } else if (msg & TWI_COND_WRITE) {
    if (m->written++)
      write_reg(m, v.u.twi.data);
    else
      m->ptr = v.u.twi.data % QE_MPU_REGS;
    reply(m, TWI_COND_ACK, sla, 1);
  } else if (msg & TWI_COND_READ) {
    /* the last, NACKed byte of a burst is read from the chip too */
    reply(m, TWI_COND_READ, sla, m->reg[m->ptr]);
    m->ptr = (m->ptr + 1) % QE_MPU_REGS;
  }
}

int qe_mpu6050_attach(qe_t *e, int addr) {
  qe_mpu6050_t *m = &e->mpu;
  if (addr < 0x08 || addr > 0x77) {
    qe_set_error(e,
                 "MPU-6050 address 0x%02x is not a 7-bit device address "
                 "(0x68, or 0x69 with AD0 high)",
                 addr);
    return QE_ERROR;
  }
  if (m->addr) {
    qe_set_error(e, "an MPU-6050 is already attached at 0x%02x", m->addr);
    return QE_ERROR;
  }
  if (e->baro.addr == addr) {
    qe_set_error(e, "the MS5611 already answers at 0x%02x", addr);
    return QE_ERROR;
  }
  m->twi = avr_io_getirq(e->avr, AVR_IOCTL_TWI_GETIRQ(0), 0);
  if (!m->twi) {
    qe_set_error(e, "simavr's atmega2560 has no TWI 0");
    return QE_ERROR;
  }
  reset_regs(m);
  /* until the host says otherwise the chip lies flat and still: +1 g on its z axis */
  m->accel[2] = STANDARD_G;
  m->temp = 25.0;
  m->addr = addr;
  avr_irq_register_notify(m->twi + TWI_IRQ_OUTPUT, twi_cb, m);
  return QE_OK;
}

int qe_mpu6050_set(qe_t *e, const double gyro_radps[3], const double accel_mps2[3], double temp_c) {
  qe_mpu6050_t *m = &e->mpu;
  if (!m->addr) {
    qe_set_error(e, "no MPU-6050 attached");
    return QE_ERROR;
  }
  int finite = isfinite(temp_c);
  for (int i = 0; i < 3; i++) finite = finite && isfinite(gyro_radps[i]) && isfinite(accel_mps2[i]);
  if (!finite) {
    qe_set_error(e, "MPU-6050 values must be finite");
    return QE_ERROR;
  }
  memcpy(m->gyro, gyro_radps, sizeof m->gyro);
  memcpy(m->accel, accel_mps2, sizeof m->accel);
  m->temp = temp_c;
  return QE_OK;
}
