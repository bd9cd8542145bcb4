// QH_HIL_STATE -> State. The host's dynamics overwrite the board's estimate with this frame
// (the paper's state overwrite), so a corrupt one must not reach the controller.
#pragma once
#include "protocol_gen.h"
#include "types.h"

namespace fc {

// Validates and copies; on an implausible value returns false and leaves out untouched.
bool hil_decode(const proto::QhHilStateIn& in, State& out);

}  // namespace fc
