// The `vilrt` Python module (imported as vilrt._vilrt by python/vilrt/__init__.py): version,
// plan format version, and the areas registered by the other binding files.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "vilrt/plan/plan.h"
#include "vilrt/vilrt.h"

PYBIND11_MODULE(_vilrt, m) {
  m.doc() = "vilrt: compile LiteViLNet models to plans and run them (Engine, Context, Pipeline).";
  m.attr("__version__") = vilrt::version();
  m.attr("plan_format_version") = vilrt::plan::kFormatVersion;
  vilrt::py::register_errors(m);
  vilrt::py::register_engine(m);
  vilrt::py::register_pipeline(m);
  vilrt::py::register_encoders(m);
}
