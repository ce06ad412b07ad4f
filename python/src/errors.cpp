// vilrt.Error and one subclass per vilrt::ErrorCategory; a C++ vilrt::Error raised anywhere in the
// module becomes the subclass of its category carrying the C++ message. Also the numpy helpers
// every area uses (conversion warning, float32 views, cv::Mat <-> ndarray).
#include <fmt/format.h>

#include <cstring>

#include "bindings.h"
#include "vilrt/error.h"

namespace vilrt::py {

namespace {
PyObject* g_error = nullptr;
PyObject* g_by_category[6] = {};
PyObject* g_conversion_warning = nullptr;

PyObject* new_class(pyb::module_& m, const char* name, PyObject* base, const char* doc) {
  const std::string full = std::string("vilrt.") + name;
  PyObject* cls = PyErr_NewExceptionWithDoc(full.c_str(), doc, base, nullptr);
  if (!cls) throw pyb::error_already_set();
  m.add_object(name, pyb::handle(cls));  // the module holds the reference
  return cls;
}
}  // namespace

void register_errors(pyb::module_& m) {
  g_error = new_class(m, "Error", PyExc_RuntimeError,
                      "Base of every vilrt error; str() is the C++ message with its category prefix.");
  struct Sub { ErrorCategory c; const char* name; PyObject* extra_base; const char* doc; };
  const Sub subs[] = {
      {ErrorCategory::InvalidArgument, "InvalidArgumentError", PyExc_ValueError,
       "A wrong argument: unknown name, wrong shape or dtype, bad option."},
      {ErrorCategory::InvalidModel, "InvalidModelError", nullptr, "A graph, model or plan that fails verification."},
      {ErrorCategory::Unsupported, "UnsupportedError", nullptr, "Valid input that vilrt does not implement."},
      {ErrorCategory::Io, "IoError", PyExc_OSError, "A file missing, unreadable, truncated or corrupt."},
      {ErrorCategory::Device, "DeviceError", nullptr, "No device, a missing feature, device lost."},
      {ErrorCategory::Internal, "InternalError", nullptr, "A bug in vilrt."},
  };
  for (const Sub& s : subs) {
    PyObject* base = g_error;
    pyb::tuple bases;
    if (s.extra_base) {
      bases = pyb::make_tuple(pyb::handle(g_error), pyb::handle(s.extra_base));
      base = bases.ptr();
    }
    g_by_category[static_cast<int>(s.c)] = new_class(m, s.name, base, s.doc);
  }
  g_conversion_warning = new_class(m, "ConversionWarning", PyExc_UserWarning,
                                   "An input array was converted (copied) to C-contiguous float32.");
  pyb::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const vilrt::Error& e) {
      const int c = static_cast<int>(e.category());
      PyObject* cls = (c >= 0 && c < 6 && g_by_category[c]) ? g_by_category[c] : g_error;
      PyErr_SetString(cls, e.what());
    }
  });
}

void warn_conversion(const std::string& message) {
  if (PyErr_WarnEx(g_conversion_warning, message.c_str(), 1) < 0) throw pyb::error_already_set();
}

std::string shape_text(const pyb::array& a) {
  std::string s;
  for (pyb::ssize_t i = 0; i < a.ndim(); ++i) s += fmt::format("{}{}", i ? "x" : "", a.shape(i));
  return s.empty() ? "scalar" : s;
}

pyb::array_t<float, pyb::array::c_style> as_f32(const pyb::handle& obj, std::string_view what) {
  using F32 = pyb::array_t<float, pyb::array::c_style>;
  if (pyb::isinstance<F32>(obj)) return pyb::reinterpret_borrow<F32>(obj);
  pyb::array a = pyb::array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    fail(ErrorCategory::InvalidArgument, "{}: expected a numpy array of float32, got a {}", what,
         std::string(pyb::str(obj.get_type().attr("__name__"))));
  }
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    fail(ErrorCategory::InvalidArgument, "{}: dtype {} cannot be used as float32 (expected float32, or a real number type to convert)",
         what, std::string(pyb::str(a.dtype())));
  const bool f32 = a.dtype().is(pyb::dtype::of<float>());
  warn_conversion(fmt::format("vilrt: {} ({} {}) converted to C-contiguous float32 (one copy per call; pass a "
                              "C-contiguous float32 array to avoid it)",
                              what, f32 ? "non-contiguous" : std::string(pyb::str(a.dtype())), shape_text(a)));
  auto converted = pyb::array_t<float, pyb::array::c_style | pyb::array::forcecast>::ensure(a);
  if (!converted) throw pyb::error_already_set();
  return pyb::reinterpret_borrow<F32>(converted);
}

pyb::array mat_to_array(const cv::Mat& m) {
  pyb::dtype dt;
  switch (m.depth()) {
    case CV_8U: dt = pyb::dtype::of<uint8_t>(); break;
    case CV_16U: dt = pyb::dtype::of<uint16_t>(); break;
    case CV_32F: dt = pyb::dtype::of<float>(); break;
    default: fail(ErrorCategory::Internal, "mat_to_array: unsupported cv::Mat depth {}", m.depth());
  }
  std::vector<pyb::ssize_t> shape{m.rows, m.cols};
  if (m.channels() > 1) shape.push_back(m.channels());
  pyb::array out(dt, shape);
  const size_t row = static_cast<size_t>(m.cols) * m.elemSize();
  auto* dst = static_cast<uint8_t*>(out.mutable_data());
  for (int r = 0; r < m.rows; ++r) std::memcpy(dst + r * row, m.ptr(r), row);
  return out;
}

cv::Mat array_to_mat(const pyb::array& a, std::string_view what) {
  if (!(a.flags() & pyb::array::c_style))
    fail(ErrorCategory::InvalidArgument, "{}: expected a C-contiguous array", what);
  int depth = -1;
  if (a.dtype().is(pyb::dtype::of<uint8_t>())) depth = CV_8U;
  else if (a.dtype().is(pyb::dtype::of<uint16_t>())) depth = CV_16U;
  else if (a.dtype().is(pyb::dtype::of<float>())) depth = CV_32F;
  else fail(ErrorCategory::InvalidArgument, "{}: dtype {} (expected uint8, uint16 or float32)", what, std::string(pyb::str(a.dtype())));
  if (a.ndim() != 2 && a.ndim() != 3)
    fail(ErrorCategory::InvalidArgument, "{}: shape {} (expected H x W or H x W x C)", what, shape_text(a));
  const int ch = a.ndim() == 3 ? static_cast<int>(a.shape(2)) : 1;
  if (ch < 1 || ch > 4) fail(ErrorCategory::InvalidArgument, "{}: {} channels (expected 1 to 4)", what, ch);
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_MAKETYPE(depth, ch),
                 const_cast<void*>(a.data()));
}

}  // namespace vilrt::py
