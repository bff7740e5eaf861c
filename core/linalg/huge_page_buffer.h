#pragma once
// Zeroed anonymous memory with transparent huge pages requested, kept across uses.
#include <cstddef>

namespace otquad::linalg {

// Fresh 4 KiB pages cost a fault each on first write, about 10 us on this (virtual) machine: 28k
// faults, 0.3 s, to first touch the 116 MB of face103k's OT factor values; 2 MiB pages take 512
// times fewer. Reusing one buffer across factorisations also keeps its pages resident.
class HugePageBuffer {
 public:
  HugePageBuffer() = default;
  HugePageBuffer(const HugePageBuffer&) = delete;
  HugePageBuffer& operator=(const HugePageBuffer&) = delete;
  ~HugePageBuffer() { release(); }

  double* data() const { return static_cast<double*>(memory_); }
  std::size_t size() const { return bytes_ / sizeof(double); }
  // Room for `count` doubles unless there is room for `needed` already (the contents are not
  // kept); false when the memory is not available.
  bool reserve(std::size_t needed, std::size_t count);

 private:
  void release();
  void* memory_ = nullptr;
  std::size_t bytes_ = 0;
};

}  // namespace otquad::linalg
