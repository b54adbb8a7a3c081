// a config is a set of named, typed, documented fields bound to members of the hyper-parameter
// structs. It is filled from TOML files and `--set key=value` overrides, rejects unknown keys,
// wrong types and out-of-range values with a message naming them, and writes itself back as
// the resolved config.toml of a run.
#pragma once
#include <string>
#include <variant>
#include <vector>

namespace superl {

class Config {
 public:
  // keys are dotted: "ppo.clip", "evo.tau"; the part before the first dot is the TOML table
  void add(const std::string& key, double* value, const std::string& doc,
           double lo = -1e300, double hi = 1e300);
  void add(const std::string& key, int* value, const std::string& doc, long lo = -2147483647,
           long hi = 2147483647);
  void add(const std::string& key, bool* value, const std::string& doc);
  void add(const std::string& key, std::string* value, const std::string& doc,
           std::vector<std::string> choices = {});

  // throws UsageError: "config FILE:LINE:COL: ..." for syntax errors, unknown keys, wrong types
  void load_file(const std::string& path);
  void load_string(const std::string& toml_text, const std::string& label);
  // "key=value"; the value is parsed by the field's type
  void set(const std::string& assignment);

  // tables that belong to another part of the program (another algorithm's section in a
  // config file written for several): load_file() and load_string() skip their keys, set()
  // refuses them, naming `owner_note` ("algo ppo reads run, ppo, genetic")
  void ignore_tables(const std::vector<std::string>& tables, const std::string& owner_note);

  bool has(const std::string& key) const;
  // true when some key lives under "prefix."
  bool is_table(const std::string& prefix) const;
  std::vector<std::string> keys() const;
  // TOML text with every field and its doc line; floats in the shortest form that reads back
  // to the same double (0.99, not 0.98999999999999999)
  std::string to_toml() const;
  // every field but `exclude` as "key = value" lines sorted by key, values as to_toml() writes
  // them: what a run's numbers depend on, free of doc strings and field order
  std::string values_text(const std::vector<std::string>& exclude = {}) const;

 private:
  struct Field {
    std::string key, doc;
    std::variant<double*, int*, bool*, std::string*> value;
    double lo = 0, hi = 0;
    std::vector<std::string> choices;
  };
  Field* find(const std::string& key);
  const Field* find(const std::string& key) const;
  std::string unknown_key_message(const std::string& key) const;
  static std::string value_text(const Field& f);
  void assign_text(Field& f, const std::string& text, const std::string& where);
  bool ignored(const std::string& key) const;
  std::vector<Field> fields_;
  std::vector<std::string> ignored_tables_;
  std::string ignored_note_;
};

// toml++ 3.3 (Debian 12) aborts, or runs into undefined behaviour, on some text (found by
// tests/fuzz/fuzz_config.cc): a table header whose name starts with a character no key starts with
// ("[\n", "[[[", "[=": an assertion; fixed after 3.3 by marzer/tomlplusplus#301), and any of
// U+00A1..U+0499 and U+FC06..U+FEFE wherever it tests them for white space ("unreachable" code;
// inside a malformed value it scans across quotes, so anywhere). Every TOML text superl parses is
// checked first; such characters are written as \uXXXX escapes (Config::to_toml does). Also
// reported: other non-ASCII outside strings and comments. No reason: nothing found.
struct TomlSpot {
  int line = 0, column = 0;
  std::string reason;
};
TomlSpot toml_unsafe_spot(const std::string& text);

// Levenshtein distance, for "did you mean" hints
int edit_distance(const std::string& a, const std::string& b);
// the closest candidate within a small distance, or ""
std::string closest(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace superl
