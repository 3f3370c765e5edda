#include <pybind11/pybind11.h>

namespace scape::bindings {
void bind_controller(pybind11::module_& /*m*/) {}
}  // namespace scape::bindings
