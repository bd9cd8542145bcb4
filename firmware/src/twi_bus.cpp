#include "twi_bus.h"

#include <Arduino.h>
#include <avr/interrupt.h>
#include <util/twi.h>

namespace twi {
namespace {

constexpr uint8_t kGo = _BV(TWINT) | _BV(TWEN) | _BV(TWIE);  // clear the flag: next bus step
// ~5 ms of polling in wait(), and a bound on the wait for a stop condition to leave the bus.
constexpr uint16_t kWaitLoops = 4000;
constexpr uint8_t kStopLoops = 200;

// The transfer in progress; the interrupt owns them while result is busy.
volatile Result state = Result::done;
const uint8_t* out_p;
uint8_t* in_p;
uint8_t out_left, in_left, sla;

void finish(Result r) {
  TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);  // stop; the interrupt stays off until the next start
  state = r;
}

// The next read byte is ACKed unless it is the last.
void receive_next() { TWCR = in_left > 1 ? kGo | _BV(TWEA) : kGo; }

// The bus reset after a transfer that did not complete in time (a device holding the bus).
void abort() {
  TWCR = 0;  // releases SDA and SCL
  TWCR = _BV(TWEN);
  state = Result::bus_error;
}

}  // namespace

void begin(uint32_t clock_hz) {
  digitalWrite(SDA, HIGH);  // the internal pull-ups, as Wire.begin() sets them
  digitalWrite(SCL, HIGH);
  TWSR = 0;  // prescaler 1
  TWBR = static_cast<uint8_t>((F_CPU / clock_hz - 16) / 2);
  TWCR = _BV(TWEN);
  state = Result::done;
}

bool idle() { return state != Result::busy; }

bool start(uint8_t address, const uint8_t* out, uint8_t n_out, uint8_t* in, uint8_t n_in) {
  if (state == Result::busy) return false;
  for (uint8_t i = kStopLoops; (TWCR & _BV(TWSTO)) && i; --i) {
  }
  out_p = out;
  in_p = in;
  out_left = n_out;
  in_left = n_in;
  sla = static_cast<uint8_t>(address << 1 | (n_out == 0 && n_in ? TW_READ : TW_WRITE));
  state = Result::busy;
  TWCR = kGo | _BV(TWSTA);
  return true;
}

Result wait() {
  for (uint16_t i = kWaitLoops; !idle() && i; --i) {
    delayMicroseconds(1);
  }
  if (!idle()) abort();
  return state;
}

Result transfer(uint8_t address, const uint8_t* out, uint8_t n_out, uint8_t* in, uint8_t n_in) {
  wait();
  start(address, out, n_out, in, n_in);
  return wait();
}

}  // namespace twi

// One interrupt per bus event (start sent, address or byte acknowledged or not, byte received).
// A byte received and acknowledged, 13 of an IMU read's 19 events, is tested before the switch
// (whose compare tree reached it after seven tests).
ISR(TWI_vect) {
  using namespace twi;
  const uint8_t status = TW_STATUS;
  if (status == TW_MR_DATA_ACK) {
    *in_p++ = TWDR;
    --in_left;
    receive_next();
    return;
  }
  switch (status) {
    case TW_START:
    case TW_REP_START:
      TWDR = sla;
      TWCR = kGo;
      break;
    case TW_MT_SLA_ACK:
    case TW_MT_DATA_ACK:
      if (out_left) {
        TWDR = *out_p++;
        --out_left;
        TWCR = kGo;
      } else if (in_left) {
        sla |= TW_READ;
        TWCR = kGo | _BV(TWSTA);  // repeated start for the read
      } else {
        finish(Result::done);
      }
      break;
    case TW_MR_SLA_ACK:
      receive_next();
      break;
    case TW_MR_DATA_NACK:
      *in_p++ = TWDR;
      --in_left;
      finish(Result::done);
      break;
    case TW_MT_SLA_NACK:
    case TW_MT_DATA_NACK:
    case TW_MR_SLA_NACK:
      finish(Result::nack);
      break;
    default:  // arbitration lost, bus error
      finish(Result::bus_error);
      break;
  }
}
