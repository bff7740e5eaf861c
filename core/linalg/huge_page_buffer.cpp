#include "core/linalg/huge_page_buffer.h"

#include <sys/mman.h>

namespace otquad::linalg {

bool HugePageBuffer::reserve(std::size_t needed, std::size_t count) {
  if (needed <= size()) return true;
  release();
  const std::size_t bytes = count * sizeof(double);
  void* memory = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (memory == MAP_FAILED) return false;
  madvise(memory, bytes, MADV_HUGEPAGE);  // advice only: without it, plain pages
  memory_ = memory;
  bytes_ = bytes;
  return true;
}

void HugePageBuffer::release() {
  if (memory_) munmap(memory_, bytes_);
  memory_ = nullptr;
  bytes_ = 0;
}

}  // namespace otquad::linalg
