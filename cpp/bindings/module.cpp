// scape._core: the Python face of the C++ core. Each area binds itself in its own file.
#include <pybind11/pybind11.h>

#include <mujoco/mujoco.h>

namespace py = pybind11;

namespace scape::bindings {
void bind_controller(py::module_& m);
void bind_simulation(py::module_& m);
void bind_can(py::module_& m);
void bind_robot(py::module_& m);
}  // namespace scape::bindings

PYBIND11_MODULE(_core, m) {
  m.doc() = "SCAPE C++ core: stiffness controller, kinematics, MuJoCo and CAN backends, control loop";
  m.attr("MUJOCO_BUILD_VERSION") = SCAPE_MUJOCO_BUILD_VERSION;
  m.def("mujoco_linked_version", [] { return std::string(mj_versionString()); },
        "Version string of the libmujoco this extension is linked to.");
  scape::bindings::bind_controller(m);
  scape::bindings::bind_simulation(m);
  scape::bindings::bind_can(m);
  scape::bindings::bind_robot(m);
}
