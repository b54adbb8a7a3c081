#include "verify/property.h"

#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <toml++/toml.h>

#include "core/config.h"
#include "core/error.h"
#include "core/fs.h"

namespace superl {

namespace {

// a declared range may be given with a little rounding in the file
constexpr double kRangeSlack = 1e-9;

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string at(const std::string& label, const toml::node& node) {
  std::ostringstream os;
  os << "property " << label << ":" << node.source().begin.line << ": ";
  return os.str();
}

std::string unknown_key(const std::string& where, const std::string& key,
                        const std::vector<std::string>& known) {
  std::string hint = closest(key, known);
  return where + "unknown key '" + key + "'" +
         (hint.empty() ? "" : " (did you mean '" + hint + "'?)") + "; known keys: " + join(known);
}

void check_keys(const std::string& label, const toml::table& t, const std::string& prefix,
                const std::vector<std::string>& known) {
  for (const auto& [k, node] : t) {
    const std::string key(k.str());
    if (std::find(known.begin(), known.end(), key) == known.end())
      throw UsageError(unknown_key(at(label, node), prefix + key, known));
  }
}

bool is_index_text(const std::string& s) {
  return !s.empty() && s.size() < 10 && std::all_of(s.begin(), s.end(), ::isdigit);
}

std::string observations_text(const TaskInfo& info) {
  // "laser_0..laser_18, target_distance, target_bearing": runs of numbered names collapsed
  std::vector<std::string> parts;
  for (int i = 0; i < info.nobs;) {
    const std::string& n = info.obs_names[i];
    const size_t us = n.find_last_of('_');
    int j = i;
    if (us != std::string::npos && is_index_text(n.substr(us + 1))) {
      const std::string stem = n.substr(0, us + 1);
      while (j + 1 < info.nobs && info.obs_names[j + 1].rfind(stem, 0) == 0 &&
             is_index_text(info.obs_names[j + 1].substr(stem.size())))
        ++j;
    }
    parts.push_back(j > i ? n + ".." + info.obs_names[j] : n);
    i = j + 1;
  }
  return join(parts);
}

std::string index_range_text(const TaskInfo& info) {
  return "task " + info.name + " has " + std::to_string(info.nobs) + " observations (indices 0.." +
         std::to_string(info.nobs - 1) + ")";
}

int obs_index(const TaskInfo& info, const std::string& name) {
  for (int i = 0; i < info.nobs; ++i)
    if (info.obs_names[i] == name) return i;
  return -1;
}

// an integer node that is a valid observation index
int index_of_node(const std::string& label, const toml::node& node, const TaskInfo& info,
                  const std::string& what) {
  if (node.is_integer()) {
    const int64_t i = *node.value<int64_t>();
    if (i < 0 || i >= info.nobs)
      throw UsageError(at(label, node) + what + " names input index " + std::to_string(i) +
                       ", but " + index_range_text(info));
    return static_cast<int>(i);
  }
  if (node.is_string()) {
    const std::string n = *node.value<std::string>();
    const int i = obs_index(info, n);
    if (i < 0)
      throw UsageError(at(label, node) + what + " names observation '" + n + "', but task " +
                       info.name + " has no such observation (it has " +
                       observations_text(info) + ")");
    return i;
  }
  throw UsageError(at(label, node) + what + " must list observation indices or names");
}

// [groups]: name -> indices
std::map<std::string, std::vector<int>> parse_groups(const std::string& label,
                                                     const toml::table* t,
                                                     const TaskInfo& info) {
  std::map<std::string, std::vector<int>> groups;
  if (!t) return groups;
  for (const auto& [k, node] : *t) {
    const std::string name(k.str());
    const std::string what = "group '" + name + "'";
    if (obs_index(info, name) >= 0)
      throw UsageError(at(label, node) + what + " has the name of an observation of task " +
                       info.name + "; pick another name");
    std::vector<int> idx;
    if (const toml::table* range = node.as_table()) {
      check_keys(label, *range, "groups." + name + ".", {"from", "to"});
      const toml::node* from = range->get("from");
      const toml::node* to = range->get("to");
      if (!from || !to)
        throw UsageError(at(label, node) + what +
                         " needs both 'from' and 'to' (inclusive indices)");
      const int a = index_of_node(label, *from, info, what);
      const int b = index_of_node(label, *to, info, what);
      if (a > b)
        throw UsageError(at(label, node) + what + ": 'from' (" + std::to_string(a) +
                         ") is after 'to' (" + std::to_string(b) + ")");
      for (int i = a; i <= b; ++i) idx.push_back(i);
    } else if (const toml::array* list = node.as_array()) {
      for (const toml::node& e : *list) idx.push_back(index_of_node(label, e, info, what));
    } else {
      throw UsageError(at(label, node) + what +
                       " must be { from = I, to = J } or a list of indices and observation names");
    }
    if (idx.empty()) throw UsageError(at(label, node) + what + " is empty");
    groups[name] = idx;
  }
  return groups;
}

double number(const std::string& label, const toml::node& node, const std::string& what) {
  if (!(node.is_integer() || node.is_floating_point()))
    throw UsageError(at(label, node) + what + " must be a number");
  const double v = *node.value<double>();
  if (!std::isfinite(v)) throw UsageError(at(label, node) + what + " must be finite");
  return v;
}

int action_index(const std::string& label, const toml::node& node, const TaskInfo& info) {
  const std::string actions = join(info.action_names);
  if (node.is_integer()) {
    const int64_t i = *node.value<int64_t>();
    if (i < 0 || i >= info.nact)
      throw UsageError(at(label, node) + "output.allowed names action " + std::to_string(i) +
                       ", but task " + info.name + " has " + std::to_string(info.nact) +
                       " actions (0.." + std::to_string(info.nact - 1) + ": " + actions + ")");
    return static_cast<int>(i);
  }
  if (node.is_string()) {
    const std::string n = *node.value<std::string>();
    for (int i = 0; i < info.nact; ++i)
      if (info.action_names[i] == n) return i;
    std::string hint = closest(n, info.action_names);
    throw UsageError(at(label, node) + "output.allowed names action '" + n + "', but task " +
                     info.name + " has no such action" +
                     (hint.empty() ? "" : " (did you mean '" + hint + "'?)") + "; its actions: " +
                     actions);
  }
  throw UsageError(at(label, node) + "output.allowed must list action names or indices");
}

}  // namespace

// what toml++ 3.3 would abort on (core/config.h)
static void check_table_headers(const std::string& text, const std::string& label) {
  if (const TomlSpot bad = toml_unsafe_spot(text); !bad.reason.empty())
    throw UsageError("property " + label + ":" + std::to_string(bad.line) + ":" +
                     std::to_string(bad.column) + ": " + bad.reason);
}

Property parse_property(const std::string& text, const std::string& label, const TaskInfo& info) {
  SUPERL_CHECK(static_cast<int>(info.obs_names.size()) == info.nobs, "task info names its inputs");
  check_table_headers(text, label);
  toml::table root;
  try {
    root = toml::parse(text, label);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << "property " << label << ":" << e.source().begin.line << ":" << e.source().begin.column
       << ": " << e.description();
    throw UsageError(os.str());
  }
  const std::string head = "property " + label + ": ";
  check_keys(label, root, "", {"name", "task", "description", "groups", "input", "output"});

  Property p;
  p.file = label;
  auto str = [&](const char* key, bool required) -> std::string {
    const toml::node* n = root.get(key);
    if (!n) {
      if (required) throw UsageError(head + "missing '" + key + "'");
      return "";
    }
    if (!n->is_string()) throw UsageError(at(label, *n) + "'" + key + "' must be a string");
    return *n->value<std::string>();
  };
  p.name = str("name", true);
  p.task = str("task", true);
  p.description = str("description", false);
  if (p.name.empty()) throw UsageError(head + "'name' is empty");
  if (p.task != info.name)
    throw UsageError(head + "property " + p.name + " is for task '" + p.task +
                "', but the policy is for task '" + info.name + "'");

  // the input box: declared ranges, then each [input] entry
  const auto groups = parse_groups(label, root["groups"].as_table(), info);
  if (root.get("groups") && !root["groups"].as_table())
    throw UsageError(at(label, *root.get("groups")) + "'groups' must be a table");
  p.lo.assign(info.obs_low.begin(), info.obs_low.end());
  p.hi.assign(info.obs_high.begin(), info.obs_high.end());
  std::vector<std::string> set_by(info.nobs);
  const toml::node* input_node = root.get("input");
  if (input_node && !input_node->as_table())
    throw UsageError(at(label, *input_node) + "'input' must be a table");
  if (const toml::table* input = root["input"].as_table()) {
    for (const auto& [k, node] : *input) {
      const std::string key(k.str());
      std::vector<int> idx;
      if (auto g = groups.find(key); g != groups.end()) {
        idx = g->second;
      } else if (const int i = obs_index(info, key); i >= 0) {
        idx = {i};
      } else if (is_index_text(key)) {
        const long i = std::strtol(key.c_str(), nullptr, 10);
        if (i >= info.nobs)
          throw UsageError(at(label, node) + "input '" + key + "' names input index " + key +
                           ", but " + index_range_text(info));
        idx = {static_cast<int>(i)};
      } else {
        std::vector<std::string> known = info.obs_names;
        std::vector<std::string> group_names;
        for (const auto& [g, unused] : groups) group_names.push_back(g);
        known.insert(known.end(), group_names.begin(), group_names.end());
        std::string hint = closest(key, known);
        throw UsageError(at(label, node) + "input '" + key + "' is not a group of this file (" +
                         (group_names.empty() ? std::string("it defines none")
                                              : "it defines " + join(group_names)) +
                         "), nor an observation of task " + info.name + " (" +
                         observations_text(info) + "), nor an index" +
                         (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
      }
      const toml::array* range = node.as_array();
      if (!range || range->size() != 2)
        throw UsageError(at(label, node) + "input '" + key + "' must be [lo, hi]");
      const double lo = number(label, *range->get(0), "input '" + key + "' lo");
      const double hi = number(label, *range->get(1), "input '" + key + "' hi");
      if (lo > hi)
        throw UsageError(at(label, node) + "input '" + key + "': lo " + fmt(lo) + " > hi " +
                         fmt(hi));
      for (int i : idx) {
        if (!set_by[i].empty())
          throw UsageError(at(label, node) + "input '" + key + "' sets " + info.obs_names[i] +
                           " (index " + std::to_string(i) + "), already set by '" + set_by[i] +
                           "'");
        set_by[i] = key;
        if (lo < info.obs_low[i] - kRangeSlack || hi > info.obs_high[i] + kRangeSlack)
          throw UsageError(at(label, node) + "input '" + key + "': [" + fmt(lo) + ", " + fmt(hi) +
                           "] is outside the declared range of " + info.obs_names[i] + " [" +
                           fmt(info.obs_low[i]) + ", " + fmt(info.obs_high[i]) + "]");
        p.lo[i] = std::max(lo, static_cast<double>(info.obs_low[i]));
        p.hi[i] = std::min(hi, static_cast<double>(info.obs_high[i]));
      }
    }
  }

  // the output condition
  const toml::node* out_node = root.get("output");
  if (!out_node || !out_node->as_table()) throw UsageError(head + "missing the [output] table");
  const toml::table& out = *out_node->as_table();
  check_keys(label, out, "output.", {"allowed", "require"});
  p.discrete = info.discrete;
  if (info.discrete) {
    if (out.get("require"))
      throw UsageError(at(label, *out.get("require")) + "task " + info.name +
                       " has discrete actions: use output.allowed, not output.require");
    const toml::node* allowed = out.get("allowed");
    if (!allowed || !allowed->as_array())
      throw UsageError(head + "output.allowed (a list of actions) is required for task " +
                       info.name);
    std::vector<int> a;
    for (const toml::node& e : *allowed->as_array()) a.push_back(action_index(label, e, info));
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
    if (a.empty())
      throw UsageError(at(label, *allowed) + "output.allowed is empty: nothing can hold");
    if (static_cast<int>(a.size()) == info.nact)
      throw UsageError(at(label, *allowed) +
                       "output.allowed allows every action: nothing to verify");
    p.allowed = a;
    std::vector<std::string> names;
    for (int i : a) names.push_back(info.action_names[i]);
    p.output_text = "greedy action in {" + join(names) + "}";
  } else {
    if (out.get("allowed"))
      throw UsageError(at(label, *out.get("allowed")) + "task " + info.name +
                       " has continuous actions: use [[output.require]], not output.allowed");
    const toml::node* req = out.get("require");
    if (!req || !req->as_array() || req->as_array()->empty())
      throw UsageError(head + "[[output.require]] (linear inequalities) is required for task " +
                       info.name);
    std::vector<std::string> texts;
    for (const toml::node& e : *req->as_array()) {
      const toml::table* t = e.as_table();
      if (!t) throw UsageError(at(label, e) + "each output.require must be a table");
      check_keys(label, *t, "output.require.", {"coeffs", "greater_than"});
      const toml::node* coeffs = t->get("coeffs");
      if (!coeffs || !coeffs->as_table())
        throw UsageError(at(label, e) + "output.require needs coeffs = { OUTPUT = number, ... }");
      LinearRequirement r;
      r.coeffs.assign(info.nact, 0.0);
      std::string text;
      for (const auto& [k, c] : *coeffs->as_table()) {
        const std::string name(k.str());
        int o = -1;
        for (int i = 0; i < info.nact; ++i)
          if (info.action_names[i] == name) o = i;
        if (o < 0) {
          std::string hint = closest(name, info.action_names);
          throw UsageError(at(label, c) + "output.require names output '" + name + "', but task " +
                           info.name + " has no such output" +
                           (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                           "; its outputs: " + join(info.action_names));
        }
        r.coeffs[o] = number(label, c, "coefficient of " + name);
        const double v = r.coeffs[o];
        text += (text.empty() ? (v < 0 ? "-" : "") : (v < 0 ? " - " : " + ")) +
                (std::abs(v) == 1.0 ? "" : fmt(std::abs(v)) + "*") + name;
      }
      if (std::all_of(r.coeffs.begin(), r.coeffs.end(), [](double v) { return v == 0.0; }))
        throw UsageError(at(label, e) + "output.require has no non-zero coefficient");
      const toml::node* gt = t->get("greater_than");
      r.margin = gt ? number(label, *gt, "greater_than") : 0.0;
      r.text = text + " > " + fmt(r.margin);
      texts.push_back(r.text);
      p.require.push_back(r);
    }
    p.output_text = join(texts, " and ");
  }
  return p;
}

Property load_property(const std::string& path, const TaskInfo& info) {
  return parse_property(read_file(path), path, info);
}

std::string properties_dir() {
  if (const char* env = std::getenv("SUPERL_DATA_DIR")) return std::string(env) + "/properties";
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n > 0) {
    buf[n] = 0;
    const std::string exe(buf);
    const std::string dir = exe.substr(0, exe.find_last_of('/'));
    for (const std::string& cand : {dir + "/data/properties", dir + "/../data/properties"})
      if (is_directory(cand)) return cand;
  }
  return "data/properties";
}

std::vector<std::string> property_files(const std::string& dir) {
  DIR* d = opendir(dir.c_str());
  if (!d) throw Error("cannot read the property folder " + dir + " (set SUPERL_DATA_DIR?)");
  std::vector<std::string> files;
  while (const dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    if (n.size() > 5 && n.compare(n.size() - 5, 5, ".toml") == 0) files.push_back(dir + "/" + n);
  }
  closedir(d);
  std::sort(files.begin(), files.end());
  return files;
}

namespace {
// name and task of a property file without validating the rest
std::pair<std::string, std::string> peek(const std::string& path) {
  const std::string text = read_file(path);
  check_table_headers(text, path);
  try {
    const toml::table t = toml::parse(text, path);
    return {t["name"].value_or(std::string()), t["task"].value_or(std::string())};
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << "property " << path << ":" << e.source().begin.line << ": " << e.description();
    throw UsageError(os.str());
  }
}
std::string stem(const std::string& path) {
  std::string s = path.substr(path.find_last_of('/') + 1);
  return s.substr(0, s.size() - 5);
}
}  // namespace

std::vector<Property> select_properties(const std::vector<std::string>& names,
                                        const std::string& dir, const TaskInfo& info) {
  std::vector<Property> out;
  if (names.empty()) {
    for (const std::string& f : property_files(dir))
      if (peek(f).second == info.name) out.push_back(load_property(f, info));
    if (out.empty()) throw UsageError("no property for task " + info.name + " in " + dir);
    return out;
  }
  std::vector<std::string> files;
  for (const std::string& name : names) {
    if (name.size() > 5 && name.compare(name.size() - 5, 5, ".toml") == 0) {
      if (!path_exists(name)) throw UsageError("--property " + name + ": no such file");
      out.push_back(load_property(name, info));
      continue;
    }
    if (files.empty()) files = property_files(dir);
    std::vector<std::string> known;
    const std::string* found = nullptr;
    for (const std::string& f : files) {
      const auto [pname, ptask] = peek(f);
      known.push_back(pname.empty() ? stem(f) : pname);
      if (!found && (pname == name || stem(f) == name)) found = &f;
    }
    if (!found) {
      std::string hint = closest(name, known);
      throw UsageError("--property " + name + ": no such property in " + dir +
                       (hint.empty() ? "" : " (did you mean " + hint + "?)") + "; known: " +
                       join(known));
    }
    out.push_back(load_property(*found, info));
  }
  return out;
}

}  // namespace superl
