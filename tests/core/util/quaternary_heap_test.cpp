// QuaternaryHeap (util/quaternary_heap.h) against std::priority_queue: the same pops, in the same
// order, for items with many equal keys (ordered totally by a tie-breaking id) and exact copies.
#include "sigparam/util/quaternary_heap.h"

#include <gtest/gtest.h>

#include <functional>
#include <queue>
#include <random>
#include <vector>

namespace sigparam {
namespace {

struct Item {
  double key;
  int id;
  bool operator>(Item const& o) const { return key != o.key ? key > o.key : id > o.id; }
  bool operator==(Item const& o) const { return key == o.key && id == o.id; }
};

TEST(QuaternaryHeap, PopsWhatAPriorityQueuePopsWithTiesAndCopies) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> key(0, 20), id(0, 50), op(0, 2);
  for (int trial = 0; trial < 50; ++trial) {
    QuaternaryHeap<Item> heap;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> reference;
    std::vector<Item> got, want;
    for (int step = 0; step < 2000; ++step) {
      if (op(rng) > 0 || reference.empty()) {  // pushes twice as often as pops
        Item const x{0.5 * key(rng), id(rng)};
        heap.push(x);
        reference.push(x);
        if (step % 7 == 0) {  // an exact copy
          heap.push(x);
          reference.push(x);
        }
      } else {
        got.push_back(heap.popMin());
        want.push_back(reference.top());
        reference.pop();
      }
      ASSERT_EQ(heap.size(), reference.size());
    }
    while (!reference.empty()) {
      got.push_back(heap.popMin());
      want.push_back(reference.top());
      reference.pop();
    }
    EXPECT_TRUE(heap.empty());
    ASSERT_EQ(got, want) << "trial " << trial;
  }
}

}  // namespace
}  // namespace sigparam
