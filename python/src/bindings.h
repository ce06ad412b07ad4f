// python/src/bindings.h — what the binding files of the `vilrt` Python module share: one
// registration function per area and the numpy <-> C++ helpers.
// Ownership: arrays returned by the helpers own their memory (numpy). Thread-safety: call with the
// GIL held. Failure: vilrt::Error, which the module translates into vilrt.Error subclasses.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <opencv2/core.hpp>
#include <string>
#include <string_view>

#include "vilrt/tensor.h"

namespace vilrt::py {

namespace pyb = pybind11;

void register_errors(pyb::module_& m);     // errors.cpp
void register_engine(pyb::module_& m);     // engine.cpp: compile, Engine, Context
void register_pipeline(pyb::module_& m);   // pipeline.cpp: Pipeline, SegmentResult
void register_encoders(pyb::module_& m);   // encoders.cpp: ADI, depth3

// Issues vilrt.ConversionWarning (a UserWarning) with `message`; throws pybind11::error_already_set
// when the warning filter turns it into an error.
void warn_conversion(const std::string& message);

// "1x3x96x320" / "(1, 3, 96, 320)" style text of an array's shape.
std::string shape_text(const pyb::array& a);

// A C-contiguous float32 view of `obj` for the input called `what`: the array itself when it
// already is one (zero-copy), else one converted copy with a ConversionWarning naming `what`.
// Raises InvalidArgument naming `what` for a non-numeric array (bool, complex, object, strings).
pyb::array_t<float, pyb::array::c_style> as_f32(const pyb::handle& obj, std::string_view what);

// A C-contiguous uint8 / float32 / uint16 numpy copy of a cv::Mat (channels as a last axis > 1).
pyb::array mat_to_array(const cv::Mat& m);
// A cv::Mat header over a C-contiguous numpy array (no copy; the array must outlive it).
cv::Mat array_to_mat(const pyb::array& a, std::string_view what);

}  // namespace vilrt::py
