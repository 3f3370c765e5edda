#include "scape/task_map.hpp"

#include <numeric>
#include <stdexcept>
#include <utility>

namespace scape {

int TaskLayout::block_offset(int block) const noexcept {
  int offset = 0;
  for (int b = 0; b < block; ++b) offset += block_sizes[b];
  return offset;
}

void TaskLayout::validate() const {
  if (size <= 0 || size > kMaxDof)
    throw std::invalid_argument("task size must be in [1, " + std::to_string(kMaxDof) + "]");
  for (const int s : block_sizes)
    if (s < 1 || s > kMaxBlockSize)
      throw std::invalid_argument("task blocks must have 1 to " + std::to_string(kMaxBlockSize) + " entries");
  if (std::accumulate(block_sizes.begin(), block_sizes.end(), 0) != size)
    throw std::invalid_argument("task block sizes must sum to the task size");
}

TaskMap::TaskMap(TaskLayout layout) : layout_(std::move(layout)) { layout_.validate(); }

}  // namespace scape
