// The attitude conversions' part of the quadhil._dynamics module (attitude_bindings.cpp).
#pragma once

#include <nanobind/nanobind.h>

void bind_attitude(nanobind::module_& m);
