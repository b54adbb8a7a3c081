// safety properties as data: data/properties/*.toml, one property per file.
//
//   name = "Theta_I0"                  # how tables and --property refer to it
//   task = "indoor"                    # registry name; checked against the policy's task
//   description = "..."                # one line
//   [groups]                           # optional named sets of observation indices
//   right = { from = 0, to = 5 }       #   an inclusive index range, or
//   ahead = [9, "laser_10"]            #   a list of indices and observation names
//   [input]                            # the input box over the normalised observation
//   right = [0.0, 0.1]                 #   key: a group, an observation name, or an index ("3")
//   target_distance = [0.0, 1.0]       #   value: [lo, hi] within the declared range
//                                      # every index not named keeps its full declared range
//   [output]                           # discrete tasks: the actions the greedy policy may take
//   allowed = ["turn_45", "turn_90"]   #   action names or indices
//   [[output.require]]                 # continuous tasks: sum_o coeffs_o * out_o > greater_than,
//   coeffs = { thrust_left = 1.0, thrust_right = -1.0 }  # every requirement must hold
//   greater_than = 0.0
//
// a discrete property holds at x when the greedy action argmax_a Q(x)_a (logits for discrete
// PPO) is allowed; a continuous one when every requirement holds for the policy's mean action.
// Every mistake (unknown key, group, observation, index or action, a range outside the
// declared one, an index set twice, another task) is a UsageError naming the file and the thing.
#pragma once
#include <string>
#include <vector>

#include "sim/task.h"

namespace superl {

// sum_o coeffs[o] * out[o] > margin
struct LinearRequirement {
  std::vector<double> coeffs;  // (nout)
  double margin = 0.0;
  std::string text;            // "thrust_left - thrust_right > 0"
};

struct Property {
  std::string name, task, description;
  std::string file;                       // where it was read from (or the label)
  std::vector<double> lo, hi;             // (nobs) the input box
  bool discrete = true;
  std::vector<int> allowed;               // discrete: allowed action indices, ascending
  std::vector<LinearRequirement> require; // continuous
  std::string output_text;                // "greedy action in {turn_45, turn_90}"
};

// parses and validates a property for a task; label names the source in messages
Property parse_property(const std::string& toml_text, const std::string& label,
                        const TaskInfo& info);
Property load_property(const std::string& path, const TaskInfo& info);

// the folder of property files: $SUPERL_DATA_DIR/properties, else data/properties beside the
// executable (or one level up), else ./data/properties
std::string properties_dir();
// the *.toml files in a folder, sorted by name; throws Error if the folder cannot be read
std::vector<std::string> property_files(const std::string& dir);

// the properties to verify on a task: each of `names` is a property name (its `name` key), a
// file stem, or a path to a .toml file; with no names, every property in dir for info.name
// (sorted by file name). Throws UsageError for a name that matches nothing (listing the known
// ones) or a property of another task.
std::vector<Property> select_properties(const std::vector<std::string>& names,
                                        const std::string& dir, const TaskInfo& info);

}  // namespace superl
