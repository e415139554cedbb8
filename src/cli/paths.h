// paths.h — where the tool looks for the default model, and folder creation.
#pragma once

#include <string>
#include <vector>

namespace cli {

// models/demo.mact next to the executable's parent folder, then in the current folder.
std::vector<std::string> default_model_candidates();
// The first candidate that exists, or "" (see default_model_candidates).
std::string find_default_model();
bool file_exists(const std::string& path);
// mkdir -p; false with a message naming the folder.
bool make_dirs(const std::string& dir, std::string* why);

}  // namespace cli
