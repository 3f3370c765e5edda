#include <pybind11/pybind11.h>

namespace scape::bindings {
void bind_can(pybind11::module_& /*m*/) {}
}  // namespace scape::bindings
