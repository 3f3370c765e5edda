#include <mujoco/mujoco.h>

namespace scape {
// Referenced so that the static library always has one object file; returns the linked MuJoCo version.
int linked_mujoco_version() { return mj_version(); }
}  // namespace scape
