// vilrt.compile, vilrt.Engine and vilrt.Context: plans from models, engines from plans, one
// inference stream per context. Context.run() binds C-contiguous float32 arrays as the context's
// input views (zero-copy), writes the outputs straight into fresh numpy arrays, and releases the GIL
// while the model runs, so contexts on several Python threads run in parallel.

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "bindings.h"
#include "vilrt/compiler/compile.h"
#include "vilrt/error.h"
#include "vilrt/onnx/model_file.h"
#include "vilrt/plan/kernel_kind.h"
#include "vilrt/plan/plan.h"
#include "vilrt/runtime/engine.h"

namespace vilrt::py {

namespace {

using EnginePtr = std::shared_ptr<const rt::Engine>;

// Python's Engine: shares the C++ Engine with every Context it created.
struct PyEngine {
  EnginePtr engine;
};

// Python's Context: owns one ExecutionContext (which holds the Engine alive) and the arrays bound
// with set_input (kept alive until rebound). `busy` serialises use from several Python threads.
struct PyContext {
  EnginePtr engine;
  std::unique_ptr<rt::ExecutionContext> ctx;
  std::vector<pyb::object> bound;  // per engine input: the array bound by set_input, or None
  std::mutex busy;
  double last_run_ms = 0;  // wall time of the last ExecutionContext::run() alone (written under `busy`)
};

pyb::tuple shape_tuple(const Shape& s) {
  pyb::tuple t(s.size());
  for (size_t i = 0; i < s.size(); ++i) t[i] = s[i];
  return t;
}

Shape array_shape(const pyb::array& a) {
  Shape s;
  for (pyb::ssize_t i = 0; i < a.ndim(); ++i) s.push_back(a.shape(i));
  return s;
}

pyb::list tensor_infos(const std::vector<rt::TensorInfo>& v) {
  pyb::list l;
  pyb::object tensor_info = pyb::module_::import("vilrt").attr("TensorInfo");
  for (const auto& t : v) l.append(tensor_info(t.name, shape_tuple(t.shape), std::string("float32")));
  return l;
}

rt::EngineOptions engine_options(const std::string& backend, int threads, const std::string& fallback, bool profile,
                                 bool log_config) {
  if (backend != "auto" && backend != "cpu" && backend != "vulkan")
    fail(ErrorCategory::InvalidArgument, "Engine: backend '{}' (expected 'auto', 'cpu' or 'vulkan')", backend);
  if (fallback != "allow-cpu" && fallback != "strict")
    fail(ErrorCategory::InvalidArgument, "Engine: fallback '{}' (expected 'allow-cpu' or 'strict')", fallback);
  if (threads < 0) fail(ErrorCategory::InvalidArgument, "Engine: threads {} (expected >= 0; 0 = one per core)", threads);
  rt::EngineOptions o;
  o.backend = backend;
  o.threads = threads;
  o.fallback = fallback == "strict" ? rt::FallbackPolicy::Strict : rt::FallbackPolicy::AllowCpu;
  o.profile = profile;
  o.log_config = log_config;
  return o;
}

// The input `name`'s array as a C-contiguous float32 view (converted once, with a warning, when
// it is not one), with its shape checked against the engine's.
pyb::array_t<float, pyb::array::c_style> checked_input(const rt::Engine& e, size_t i, const pyb::handle& obj) {
  const rt::TensorInfo& info = e.inputs()[i];
  // Shape first, so that a wrong shape is reported before any conversion warning.
  if (pyb::isinstance<pyb::array>(obj)) {
    const auto a = pyb::reinterpret_borrow<pyb::array>(obj);
    if (array_shape(a) != info.shape)
      fail(ErrorCategory::InvalidArgument, "input '{}': shape {} but the plan expects {}", info.name, shape_text(a),
           shape_str(info.shape));
  }
  auto f = as_f32(obj, "input '" + info.name + "'");
  if (array_shape(f) != info.shape)
    fail(ErrorCategory::InvalidArgument, "input '{}': shape {} but the plan expects {}", info.name, shape_text(f),
         shape_str(info.shape));
  return f;
}

pyb::dict run_context(PyContext& c, const std::optional<pyb::dict>& inputs) {
  const rt::Engine& e = *c.engine;
  std::vector<pyb::object> keep;  // arrays used by this run (alive while the GIL is released)
  if (inputs) {
    for (const auto& [k, v] : *inputs) {
      const std::string name = pyb::str(k);
      bool known = false;
      for (const auto& in : e.inputs()) known |= in.name == name;
      if (!known) {
        std::string names;
        for (const auto& in : e.inputs()) names += (names.empty() ? "'" : ", '") + in.name + "'";
        fail(ErrorCategory::InvalidArgument, "run: '{}' is not an input of the plan (inputs: {})", name, names);
      }
    }
  }
  std::vector<pyb::array_t<float, pyb::array::c_style>> views(e.inputs().size());
  for (size_t i = 0; i < e.inputs().size(); ++i) {
    const auto& info = e.inputs()[i];
    if (inputs && inputs->contains(info.name.c_str())) {
      views[i] = checked_input(e, i, (*inputs)[info.name.c_str()]);
    } else if (!c.bound[i].is_none()) {
      views[i] = pyb::reinterpret_borrow<pyb::array_t<float, pyb::array::c_style>>(c.bound[i]);
    } else {
      std::string names;
      for (const auto& in : e.inputs()) names += (names.empty() ? "'" : ", '") + in.name + "'";
      fail(ErrorCategory::InvalidArgument, "run: input '{}' ({}) not given (the plan's inputs: {})", info.name,
           shape_str(info.shape), names);
    }
  }
  pyb::dict out;
  std::vector<pyb::array_t<float>> outs;
  for (const auto& o : e.outputs()) {
    std::vector<pyb::ssize_t> shape(o.shape.begin(), o.shape.end());
    outs.emplace_back(shape);
  }
  {
    pyb::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(c.busy);
    for (size_t i = 0; i < views.size(); ++i)
      c.ctx->set_input(e.inputs()[i].name, rt::ConstTensorView(views[i].data(), e.inputs()[i].shape));
    for (size_t i = 0; i < outs.size(); ++i)
      c.ctx->set_output(e.outputs()[i].name, rt::TensorView(outs[i].mutable_data(), e.outputs()[i].shape));
    const auto t0 = std::chrono::steady_clock::now();
    c.ctx->run();
    c.last_run_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  for (size_t i = 0; i < outs.size(); ++i) out[pyb::str(e.outputs()[i].name)] = outs[i];
  return out;
}

}  // namespace

void register_engine(pyb::module_& m) {
  m.def(
      "compile",
      [](const std::filesystem::path& model, const std::filesystem::path& output, const std::string& precision,
         const std::string& backend, const std::vector<std::string>& fp32_nodes,
         const std::optional<std::string>& shapes) {
        compiler::CompileOptions o;
        if (precision != "fp32" && precision != "fp16")
          fail(ErrorCategory::InvalidArgument, "compile: precision '{}' (expected 'fp32' or 'fp16')", precision);
        if (backend != "cpu" && backend != "vulkan")
          fail(ErrorCategory::InvalidArgument, "compile: backend '{}' (expected 'cpu' or 'vulkan')", backend);
        o.fp16 = precision == "fp16";
        o.backend = backend == "vulkan" ? plan::Backend::Vulkan : plan::Backend::Cpu;
        o.fp32_nodes = fp32_nodes;
        {
          pyb::gil_scoped_release nogil;
          const ir::Graph g = onnx::load_model_file(model, shapes.value_or(""));
          const auto r = compiler::compile(g, o);
          plan::save_plan(r.plan, output);
        }
        return output.string();
      },
      pyb::arg("model_path"), pyb::arg("output"), pyb::kw_only(), pyb::arg("precision") = "fp32",
      pyb::arg("backend") = "cpu", pyb::arg("fp32_nodes") = std::vector<std::string>{},
      pyb::arg("shapes") = pyb::none(),
      "Compiles a model (.onnx or .vgraph) into a plan file, as `vilrt compile`; returns the plan's path.");

  pyb::class_<PyEngine>(m, "Engine", "A loaded, verified plan prepared for a backend (immutable, shareable).")
      .def(pyb::init([](const std::filesystem::path& plan, const std::string& backend, int threads,
                        const std::string& fallback, bool profile, bool log_config) {
             const auto o = engine_options(backend, threads, fallback, profile, log_config);
             pyb::gil_scoped_release nogil;
             return PyEngine{rt::Engine::load(plan, o)};
           }),
           pyb::arg("plan"), pyb::kw_only(), pyb::arg("backend") = "auto", pyb::arg("threads") = 0,
           pyb::arg("fallback") = "allow-cpu", pyb::arg("profile") = false, pyb::arg("log_config") = false)
      .def_property_readonly("inputs", [](const PyEngine& e) { return tensor_infos(e.engine->inputs()); })
      .def_property_readonly("outputs", [](const PyEngine& e) { return tensor_infos(e.engine->outputs()); })
      .def_property_readonly("backend", [](const PyEngine& e) { return e.engine->primary_backend(); })
      .def_property_readonly("plan_hash", [](const PyEngine& e) { return e.engine->plan_hash(); })
      .def("describe", [](const PyEngine& e) { return e.engine->describe(); })
      .def("fallback_report",
           [](const PyEngine& e) {
             pyb::dict r;
             r["backend"] = e.engine->primary_backend();
             r["backends"] = e.engine->backend_names();
             r["note"] = e.engine->fallback_note();
             r["kernels"] = e.engine->plan().kernels.size();
             pyb::list ks;
             for (const auto& k : e.engine->fallback_kernels()) {
               pyb::dict d;
               d["index"] = k.index;
               d["name"] = k.name;
               d["kind"] = plan::kernel_kind_name(k.kind);
               d["reason"] = k.reason;
               ks.append(d);
             }
             r["on_cpu"] = ks;
             return r;
           })
      .def("create_context",
           [](const PyEngine& e) {
             auto c = std::make_unique<PyContext>();
             c->engine = e.engine;
             c->ctx = e.engine->create_context();
             c->bound.assign(e.engine->inputs().size(), pyb::none());
             return c;
           })
      .def("__repr__", [](const PyEngine& e) { return "<vilrt.Engine " + e.engine->describe() + ">"; });

  pyb::class_<PyContext>(m, "Context", "One inference stream of an Engine; one Python thread at a time.")
      .def("run", &run_context, pyb::arg("inputs") = pyb::none(),
           "Runs the model on {name: array}; returns {output name: float32 array}.")
      .def(
          "set_input",
          [](PyContext& c, const std::string& name, const pyb::handle& array) {
            const size_t i = c.engine->input_index(name);
            auto f = checked_input(*c.engine, i, array);
            std::lock_guard<std::mutex> lock(c.busy);
            c.ctx->set_input(name, rt::ConstTensorView(f.data(), c.engine->inputs()[i].shape));
            c.bound[i] = f;
          },
          pyb::arg("name"), pyb::arg("array"),
          "Binds an array as an input for the following run() calls (read in place when C-contiguous float32).")
      .def_property_readonly(
          "last_run_ms",
          [](PyContext& c) {
            std::lock_guard<std::mutex> lock(c.busy);
            return c.last_run_ms;
          },
          "Milliseconds the last run() spent in the C++ ExecutionContext::run() alone (0 before the first run); "
          "run()'s wall time minus this is the Python call overhead.")
      .def_property_readonly("engine", [](const PyContext& c) { return PyEngine{c.engine}; });
}

}  // namespace vilrt::py
