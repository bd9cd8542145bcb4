#include "esc_output.h"

#include <avr/io.h>

#include "protocol_gen.h"

namespace {

constexpr bool usable(uint8_t timer, char channel) {
  return (timer == 3 || timer == 4) && channel >= 'A' && channel <= 'C';
}
static_assert(usable(proto::kMotorTimer[0], proto::kMotorChannel[0]) &&
                  usable(proto::kMotorTimer[1], proto::kMotorChannel[1]) &&
                  usable(proto::kMotorTimer[2], proto::kMotorChannel[2]) &&
                  usable(proto::kMotorTimer[3], proto::kMotorChannel[3]),
              "motor outputs must be OC3A..C or OC4A..C");

constexpr uint16_t kTop = F_CPU / 8 / proto::kEscPwmHz - 1;  // 4999: 2.5 ms of 0.5 us ticks

// pulse = (OCR + 1) ticks of 0.5 us
uint16_t ticks(uint16_t us) { return static_cast<uint16_t>(2 * us - 1); }

}  // namespace

void EscOutput::begin(uint16_t min_us) {
  // Stopped in normal mode, where OCR writes reach the compare registers at once.
  TCCR3A = TCCR3B = TCCR4A = TCCR4B = 0;
  TCNT3 = TCNT4 = 0;
  ICR3 = ICR4 = kTop;
  uint8_t com3 = 0, com4 = 0;
  for (uint8_t i = 0; i < 4; ++i) {
    const uint8_t ch = static_cast<uint8_t>(proto::kMotorChannel[i] - 'A');
    const bool t3 = proto::kMotorTimer[i] == 3;
    ocr_[i] = (t3 ? &OCR3A : &OCR4A) + ch;
    *ocr_[i] = ticks(min_us);
    us_[i] = min_us;
    (t3 ? com3 : com4) |= static_cast<uint8_t>(_BV(COM3A1) >> (2 * ch));  // non-inverting
    (t3 ? DDRE : DDRH) |= static_cast<uint8_t>(_BV(PE3) << ch);           // OCnA..C = Pn3..5
  }
  TCCR3A = static_cast<uint8_t>(com3 | _BV(WGM31));  // mode 14: WGM3:0 = 1110, still stopped
  TCCR3B = _BV(WGM33) | _BV(WGM32);
  TCCR4A = static_cast<uint8_t>(com4 | _BV(WGM41));
  TCCR4B = _BV(WGM43) | _BV(WGM42);
  // Again into the PWM modes' double buffers, which load the compare registers at BOTTOM: the
  // first pulse and every later one is min_us.
  for (volatile uint16_t* ocr : ocr_) *ocr = ticks(min_us);
  TCCR3B |= _BV(CS31);  // clk/8
  TCCR4B |= _BV(CS41);
}

void EscOutput::write(const fc::Motors& m) {
  for (uint8_t i = 0; i < 4; ++i) {
    if (m.us[i] == us_[i]) continue;
    us_[i] = m.us[i];
    *ocr_[i] = ticks(m.us[i]);
  }
}
