// paths.cpp — default model lookup and mkdir -p (see paths.h).
#include "paths.h"

#include <cerrno>
#include <cstring>
#include <sys/stat.h>
#include <unistd.h>

namespace cli {

std::vector<std::string> default_model_candidates() {
    std::vector<std::string> c;
    char buf[4096];
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n > 0) {
        std::string exe(buf, (size_t)n);
        const size_t s1 = exe.rfind('/');
        if (s1 != std::string::npos) {
            const std::string dir = exe.substr(0, s1);  // folder of the executable
            const size_t s2 = dir.rfind('/');
            const std::string parent = s2 == std::string::npos ? "." : (s2 == 0 ? "/" : dir.substr(0, s2));
            c.push_back(parent + "/models/demo.mact");
        }
    }
    c.push_back("models/demo.mact");
    return c;
}

bool file_exists(const std::string& path) {
    struct stat st;
    return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string find_default_model() {
    for (const auto& p : default_model_candidates())
        if (file_exists(p)) return p;
    return "";
}

bool dirs_creatable(const std::string& dir, std::string* why) {
    if (dir.empty()) {
        *why = "output folder is empty";
        return false;
    }
    std::string p = dir;
    for (;;) {
        struct stat st;
        if (stat(p.c_str(), &st) == 0) {
            if (!S_ISDIR(st.st_mode)) {
                *why = "'" + p + "' is not a folder";
                return false;
            }
            if (access(p.c_str(), W_OK | X_OK) != 0) {
                *why = "folder '" + p + "' is not writable";
                return false;
            }
            return true;
        }
        if (errno != ENOENT) {
            *why = "cannot use '" + p + "': " + std::strerror(errno);
            return false;
        }
        while (p.size() > 1 && p.back() == '/') p.pop_back();
        const size_t s = p.rfind('/');
        if (s == std::string::npos) p = ".";
        else p = s == 0 ? "/" : p.substr(0, s);
    }
}

bool make_dirs(const std::string& dir, std::string* why) {
    if (dir.empty()) {
        *why = "output folder is empty";
        return false;
    }
    for (size_t i = 1; i <= dir.size(); i++) {
        if (i < dir.size() && dir[i] != '/') continue;
        const std::string part = dir.substr(0, i);
        if (mkdir(part.c_str(), 0755) != 0 && errno != EEXIST) {
            *why = "cannot create folder '" + part + "': " + std::strerror(errno);
            return false;
        }
    }
    struct stat st;
    if (stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
        *why = "'" + dir + "' is not a folder";
        return false;
    }
    return true;
}

}  // namespace cli
