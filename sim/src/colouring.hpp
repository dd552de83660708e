#pragma once
// Greedy graph colouring of constraints: constraints of one colour share no movable particle, so each colour can be
// projected in parallel while the colours run in order (Gauss-Seidel across colours). Particles with zero inverse
// mass never move and so never conflict. The colouring depends only on the model, never on threads.
#include <array>
#include <cstdint>
#include <vector>

#include "eti/sim/model.hpp"

namespace eti::sim::detail {
template <class ParticlesOf>
Model::Colouring colour_constraints(std::size_t count, std::size_t particle_count,
                                    const std::vector<double>& inverse_masses, ParticlesOf&& particles_of) {
  Model::Colouring result;
  if (count == 0) return result;
  std::vector<std::vector<std::uint64_t>> used(particle_count);  // per particle: bit set of colours it is in
  std::vector<std::int32_t> colour(count);
  std::int32_t colour_count = 0;
  for (std::size_t c = 0; c < count; ++c) {
    const std::array<std::int32_t, 4> ids = particles_of(c);
    std::int32_t chosen = 0;
    for (;; ++chosen) {
      const std::size_t word = static_cast<std::size_t>(chosen) / 64;
      const std::uint64_t bit = std::uint64_t{1} << (chosen % 64);
      bool free = true;
      for (const std::int32_t p : ids) {
        if (p < 0 || inverse_masses[static_cast<std::size_t>(p)] == 0.0) continue;
        const auto& bits = used[static_cast<std::size_t>(p)];
        if (word < bits.size() && (bits[word] & bit)) {
          free = false;
          break;
        }
      }
      if (free) break;
    }
    const std::size_t word = static_cast<std::size_t>(chosen) / 64;
    for (const std::int32_t p : ids) {
      if (p < 0 || inverse_masses[static_cast<std::size_t>(p)] == 0.0) continue;
      auto& bits = used[static_cast<std::size_t>(p)];
      if (bits.size() <= word) bits.resize(word + 1, 0);
      bits[word] |= std::uint64_t{1} << (chosen % 64);
    }
    colour[c] = chosen;
    colour_count = std::max(colour_count, chosen + 1);
  }
  result.colour_starts.assign(static_cast<std::size_t>(colour_count) + 1, 0);
  for (const std::int32_t k : colour) ++result.colour_starts[static_cast<std::size_t>(k) + 1];
  for (std::int32_t k = 0; k < colour_count; ++k)
    result.colour_starts[static_cast<std::size_t>(k) + 1] += result.colour_starts[static_cast<std::size_t>(k)];
  std::vector<std::int32_t> fill(result.colour_starts.begin(), result.colour_starts.end() - 1);
  result.order.resize(count);
  for (std::size_t c = 0; c < count; ++c)
    result.order[static_cast<std::size_t>(fill[static_cast<std::size_t>(colour[c])]++)] = static_cast<std::int32_t>(c);
  return result;
}
}  // namespace eti::sim::detail
