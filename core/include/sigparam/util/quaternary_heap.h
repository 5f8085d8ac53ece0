// A min-heap with four children per node: half the levels of a binary heap, whose sift-downs were
// the main cost of the segmentation's floods (charts/segment.cpp). T needs operator>. Under a total
// order (equal items identical) it pops the same sequence as std::priority_queue<T, std::vector<T>,
// std::greater<T>>, so swapping one for the other changes no result.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace sigparam {

template <typename T>
class QuaternaryHeap {
 public:
  void reserve(size_t n) { a_.reserve(n); }
  bool empty() const { return a_.empty(); }
  size_t size() const { return a_.size(); }
  void push(T const& x) {
    size_t i = a_.size();
    a_.push_back(x);
    while (i > 0) {
      size_t const parent = (i - 1) / 4;
      if (!(a_[parent] > x)) break;
      a_[i] = a_[parent];
      i = parent;
    }
    a_[i] = x;
  }
  // The least item, removed. The heap must not be empty.
  T popMin() {
    T const top = a_.front();
    T const last = a_.back();
    a_.pop_back();
    size_t const n = a_.size();
    if (n > 0) {
      size_t i = 0;
      for (;;) {
        size_t const first = 4 * i + 1;
        if (first >= n) break;
        size_t best = first;
        size_t const end = std::min(first + 4, n);
        for (size_t c = first + 1; c < end; ++c)
          if (a_[best] > a_[c]) best = c;
        if (!(last > a_[best])) break;
        a_[i] = a_[best];
        i = best;
      }
      a_[i] = last;
    }
    return top;
  }

 private:
  std::vector<T> a_;
};

}  // namespace sigparam
