#include "rc_setpoint.h"

#include "fastmath.h"
#include "rc_commands.h"

namespace fc {
namespace {

using namespace proto;

constexpr int32_t kTiltScale = stick_scale(kRcTiltMax);
constexpr int32_t kYawRateScale = stick_scale(kRcYawRateMax);
constexpr int32_t kOffsetScale = stick_scale(kRcOffsetMax);
constexpr int32_t kAltScale = static_cast<int32_t>((kRcAltMax * 65536u + 500u) / 1000u);
constexpr uint16_t kMaxDtMs = 100;  // a longer gap between samples integrates no more yaw

static_assert(kRcTiltMax <= 15000 && kRcOffsetMax <= 16000 && kRcAltMax <= 30000,
              "stick maxima keep every setpoint inside int16");
// yaw_rate_max (1e-3 rad/s) * kMaxDtMs = 1e-5 rad = 0.1 angle LSB: the remainder is in 1e-2 LSB.
static_assert(kLsbAngle == 1.0e-4f && kLsbRate == 1.0e-3f, "the yaw integration's units");

uint16_t clamp_throttle(uint16_t us) { return us < 1000 ? 0 : (us > 2000 ? 1000 : us - 1000); }

}  // namespace

int16_t stick(uint16_t us, int32_t scale) {
  int16_t d = static_cast<int16_t>(us > 2000 ? 500 : (us < 1000 ? -500 : us - 1500));
  const bool negative = d < 0;
  if (negative) d = static_cast<int16_t>(-d);
  if (d <= static_cast<int16_t>(kRcDeadbandUs)) return 0;
  const int16_t v =
      static_cast<int16_t>((static_cast<int32_t>(d - kRcDeadbandUs) * scale + 0x8000) >> 16);
  return negative ? static_cast<int16_t>(-v) : v;
}

int16_t throttle_altitude(uint16_t us) {
  return static_cast<int16_t>((static_cast<int32_t>(clamp_throttle(us)) * kAltScale + 0x8000) >>
                              16);
}

uint16_t throttle_collective(uint16_t us, uint16_t idle_us, uint16_t max_us) {
  return static_cast<uint16_t>(idle_us + static_cast<uint32_t>(clamp_throttle(us)) *
                                             (max_us - idle_us) / 1000u);
}

void RcSetpoint::reset(const State& s) {
  yaw_ = s.yaw;
  yaw_rest_ = 0;
  anchor_x_ = s.x;
  anchor_y_ = s.y;
  started_ = false;
}

void RcSetpoint::update(const uint16_t* ch, const State& s, uint32_t now_ms, bool z_measured,
                        uint16_t idle_us, uint16_t max_us, Setpoint& out) {
  // Heading hold: yaw += rate * dt. rate (1e-3 rad/s) * dt (ms) is in 1e-6 rad = 1e-2 LSB.
  const uint32_t dt = started_ ? now_ms - last_ms_ : 0;
  last_ms_ = now_ms;
  started_ = true;
  // Throttle low: the yaw stick gives stick commands (rc_commands.h), it does not turn.
  const int16_t rate = ch[kRcThrottle] < kRcStickLowUs ? 0 : stick(ch[kRcYaw], kYawRateScale);
  const int32_t turn =
      static_cast<int32_t>(rate) * static_cast<int16_t>(dt > kMaxDtMs ? kMaxDtMs : dt) + yaw_rest_;
  const int32_t whole = turn / 100;
  yaw_rest_ = static_cast<int16_t>(turn - whole * 100);
  yaw_ = static_cast<int16_t>(wrap_pi(yaw_ + whole));

  const bool position = aux_position(ch[kRcAux2]) == 2;
  if (position && !position_) {
    anchor_x_ = s.x;
    anchor_y_ = s.y;
  }
  position_ = position;

  out.mode = position ? Mode::position : Mode::attitude;
  out.yaw = yaw_;
  out.roll = stick(ch[kRcRoll], kTiltScale);
  out.pitch = static_cast<int16_t>(-stick(ch[kRcPitch], kTiltScale));
  out.x = anchor_x_;
  out.y = anchor_y_;
  if (position) {
    const int32_t fwd = stick(ch[kRcPitch], kOffsetScale), right = stick(ch[kRcRoll], kOffsetScale);
    const int32_t c = cos_q15(yaw_), sn = sin_q15(yaw_);
    out.x = sat16(anchor_x_ + round_q15(c * fwd - sn * right));
    out.y = sat16(anchor_y_ + round_q15(sn * fwd + c * right));
    out.roll = out.pitch = 0;
  }
  if (z_measured) {
    out.z = static_cast<int16_t>(-throttle_altitude(ch[kRcThrottle]));
    out.collective_us = 0;
  } else {
    out.z = 0;
    out.collective_us = throttle_collective(ch[kRcThrottle], idle_us, max_us);
  }
}

}  // namespace fc
