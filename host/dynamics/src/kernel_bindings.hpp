// The native lockstep loop's part of the quadhil._dynamics module (kernel_bindings.cpp).
#pragma once

#include <nanobind/nanobind.h>

void bind_kernel(nanobind::module_& m);
