// lookups shared by the registries (tasks, learners, strategies, algorithms): each is a list of
// specs with a `name`
#pragma once
#include <string>
#include <vector>

#include "core/error.h"

namespace superl {

// "a, b, c": the names of a registry, in its order
template <class Spec>
std::string names_of(const std::vector<Spec>& specs) {
  std::string out;
  for (const Spec& s : specs) out += (out.empty() ? "" : ", ") + s.name;
  return out;
}

// the spec called `name`, or null
template <class Spec>
const Spec* find_named(const std::vector<Spec>& specs, const std::string& name) {
  for (const Spec& s : specs)
    if (s.name == name) return &s;
  return nullptr;
}

// the spec called `name`; throws UsageError "unknown <what> 'name' (valid: ...)"
template <class Spec>
const Spec& spec_named(const std::vector<Spec>& specs, const std::string& name, const char* what) {
  if (const Spec* s = find_named(specs, name)) return *s;
  throw UsageError("unknown " + std::string(what) + " '" + name + "' (valid: " + names_of(specs) +
                   ")");
}

}  // namespace superl
