#pragma once
// Objects a binding works on with the GIL released (an IkData during a solve, a controller
// during its step): a second call on the same object from another Python thread raises instead
// of racing on its memory. The registry is touched only with the GIL held, so it needs no lock.
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>
#include <unordered_set>

namespace dshumanoid_bindings {

inline std::unordered_set<const void*>& objects_in_use() {
  static std::unordered_set<const void*> objects;  // inline function: one set for the whole module
  return objects;
}

/// Raises ValueError when object is in use by a call running in another thread (GIL held).
inline void check_not_in_use(const void* object, const char* what) {
  if (objects_in_use().count(object))
    throw std::invalid_argument(std::string(what) +
                                " is in use by a call running in another thread: give each thread its own");
}

/// Marks object in use for its lifetime; create it (GIL held) before py::gil_scoped_release and
/// let it end after the release's scope, so that it is also released with the GIL held.
class InUse {
 public:
  InUse(const void* object, const char* what) : object_(object) {
    if (!objects_in_use().insert(object).second)
      throw std::invalid_argument(std::string(what) +
                                  " is in use by a call running in another thread: give each thread its own");
  }
  ~InUse() { objects_in_use().erase(object_); }
  InUse(const InUse&) = delete;
  InUse& operator=(const InUse&) = delete;

 private:
  const void* object_;
};

}  // namespace dshumanoid_bindings
