// validate()'s result (docs/conventions.md): every problem found, "; "-separated; "" when none.
#pragma once

#include <string>
#include <vector>

namespace mcl::motion {

inline std::string join_problems(const std::vector<std::string>& problems) {
  std::string out;
  for (const auto& p : problems) out += (out.empty() ? "" : "; ") + p;
  return out;
}

}  // namespace mcl::motion
