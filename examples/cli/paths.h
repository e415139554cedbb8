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
// Whether make_dirs(dir) can succeed: the nearest existing ancestor (or dir
// itself) is a writable folder. Checked before a long generation.
bool dirs_creatable(const std::string& dir, std::string* why);
// mkdir -p; false with a message naming the folder.
bool make_dirs(const std::string& dir, std::string* why);

}  // namespace cli
