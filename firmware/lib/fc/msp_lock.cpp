// QH_LOCK: the config lock, its key and the growing wait after a wrong one.
#include "msp_handler.h"
#include "msp_reply.h"

namespace fc {

using namespace proto;
using namespace msp_reply;

// Unlocked, `on` sets the key it brings; locked, both modes need the board's key.
bool MspHandler::key_fits(const QhLockIn& in) {
  if (locked_) return in.key == key_;
  if (in.lock == static_cast<uint8_t>(Lock::on)) key_ = in.key;
  return true;
}

uint8_t MspHandler::lock(uint8_t cmd, const QhLockIn& in, uint32_t now_ms, uint8_t* out) {
  constexpr uint8_t kStatus = static_cast<uint8_t>(Lock::status);
  static_assert(
      static_cast<uint8_t>(Lock::off) < kStatus && static_cast<uint8_t>(Lock::on) < kStatus,
      "the modes that change the lock come before status");
  if (in.lock > kStatus) return bad_value(cmd, out);
  // the wait after a wrong key; wrapping-safe, and over once the clock passes it
  if (waiting_ && static_cast<int32_t>(now_ms - retry_at_ms_) >= 0) waiting_ = false;
  if (in.lock < kStatus) {
    if (in.key == 0 || in.key == 0xFFFFFFFFUL) return bad_value(cmd, out);  // no key
    if (fc_.armed() || waiting_) return refuse(out, cmd);
    if (!key_fits(in)) {
      if (bad_keys_ < 0xFFFF) ++bad_keys_;
      if (bad_streak_ < 16) ++bad_streak_;
      const uint32_t wait = static_cast<uint32_t>(kLockDelayMs) << (bad_streak_ - 1);
      retry_at_ms_ = now_ms + (wait < kLockDelayMaxMs ? wait : kLockDelayMaxMs);
      waiting_ = true;
      return refuse(out, cmd);
    }
    bad_streak_ = 0;
    locked_ = in.lock == static_cast<uint8_t>(Lock::on);
    board_.save_lock(locked_, key_);
  }
  QhLockOut r;
  r.locked = locked_;
  r.refused = fc_.counters.lock_refused;
  r.bad_keys = bad_keys_;
  r.wait_ms = waiting_ ? static_cast<uint16_t>(retry_at_ms_ - now_ms) : 0;
  return reply(out, cmd, r);
}

}  // namespace fc
