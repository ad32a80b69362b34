#pragma once
// Pickling of bound classes by a dict of named fields ({field: value}); unpickling a state with a
// field missing or unknown raises ValueError naming them (a state pickled by another version).
#include <pybind11/pybind11.h>

#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace dshumanoid_bindings {

/// The state as a dict holding exactly `fields`; ValueError naming the missing and unknown ones.
inline pybind11::dict checked_state(const pybind11::handle& state, const std::string& class_name,
                                    const std::vector<std::string>& fields) {
  namespace py = pybind11;
  if (!py::isinstance<py::dict>(state))
    throw std::invalid_argument(class_name + " pickle state must be a dict of fields, got " +
                                py::str(py::type::handle_of(state).attr("__name__")).cast<std::string>());
  const py::dict d = py::reinterpret_borrow<py::dict>(state);
  const std::set<std::string> expected(fields.begin(), fields.end());
  std::string missing, unknown;
  for (const auto& f : fields)
    if (!d.contains(f)) missing += (missing.empty() ? "'" : ", '") + f + "'";
  for (const auto& item : d) {
    const std::string key = py::str(item.first).cast<std::string>();
    if (!py::isinstance<py::str>(item.first) || !expected.count(key))
      unknown += (unknown.empty() ? "'" : ", '") + key + "'";
  }
  if (!missing.empty() || !unknown.empty()) {
    std::string msg = class_name + " pickle state:";
    if (!missing.empty()) msg += " missing field(s) " + missing + ";";
    if (!unknown.empty()) msg += " unknown field(s) " + unknown + ";";
    std::string all;
    for (const auto& f : fields) all += (all.empty() ? "" : ", ") + f;
    throw std::invalid_argument(msg + " expected exactly: " + all);
  }
  return d;
}

/// One field of a checked state as V; ValueError naming the field when it does not convert.
template <class V>
V state_field(const pybind11::dict& state, const std::string& class_name, const char* field) {
  namespace py = pybind11;
  try {
    return state[field].cast<V>();
  } catch (const py::cast_error&) {
    throw std::invalid_argument(class_name + " pickle state: field '" + field + "' has the wrong type or size (" +
                                py::str(py::type::handle_of(state[field]).attr("__name__")).cast<std::string>() + ")");
  }
}

/// {field: the object's attribute of that name} for each of `fields`: the pickle state.
inline pybind11::dict attribute_state(const pybind11::object& self, const std::vector<std::string>& fields) {
  pybind11::dict state;
  for (const auto& f : fields) state[pybind11::str(f)] = self.attr(f.c_str());
  return state;
}

/// Pickling with the state attribute_state(self, fields); unpickling checks the state's fields and
/// rebuilds the object with build(checked state, class name) -> T.
template <class T, class... Options, class Build>
void def_pickle_with(pybind11::class_<T, Options...>& cls, const std::vector<std::string>& fields, Build build) {
  namespace py = pybind11;
  const std::string name = py::str(cls.attr("__name__")).cast<std::string>();
  cls.def(py::pickle([fields](const py::object& self) { return attribute_state(self, fields); },
                     [fields, name, build](const py::object& state) {
                       return build(checked_state(state, name, fields), name);
                     }));
}

/// Pickling by the Python attributes `fields` of a settings class with a default constructor:
/// unpickling builds T() and assigns each attribute through its setter (its conversion applies).
template <class T, class... Options>
void def_pickle_by_attributes(pybind11::class_<T, Options...>& cls, const std::vector<std::string>& fields) {
  namespace py = pybind11;
  def_pickle_with(cls, fields, [fields](const py::dict& d, const std::string& name) {
    T value{};
    {
      py::object view = py::cast(&value, py::return_value_policy::reference);
      for (const auto& f : fields) {
        const py::object field_value = d[py::str(f)];
        try {
          view.attr(f.c_str()) = field_value;
        } catch (py::error_already_set& e) {
          // a setter's TypeError lists pybind11's signatures: name the type instead
          if (e.matches(PyExc_TypeError))
            throw std::invalid_argument(name + " pickle state: field '" + f + "' has the wrong type or size (" +
                                        py::str(py::type::handle_of(field_value).attr("__name__")).cast<std::string>() + ")");
          throw std::invalid_argument(name + " pickle state: field '" + f + "': " + py::str(e.value()).cast<std::string>());
        }
      }
    }
    return value;
  });
}

/// Pickling through the constructor of a parameter class: the state is {keyword: attribute of the
/// same name}, unpickling calls the class with those keywords (the constructor's checks apply).
template <class T, class... Options>
void def_pickle_by_constructor(pybind11::class_<T, Options...>& cls, const std::vector<std::string>& fields) {
  namespace py = pybind11;
  def_pickle_with(cls, fields, [](const py::dict& d, const std::string& name) {
    py::object built;
    try {
      built = py::type::of<T>()(**d);
    } catch (py::error_already_set& e) {
      throw std::invalid_argument(name + " pickle state: " + py::str(e.value()).cast<std::string>());
    }
    return built.cast<T>();
  });
}

}  // namespace dshumanoid_bindings
