// json_out.cpp — joints as JSON (see json_out.h).
#include "io/json_out.h"

#include <cmath>
#include <cstdlib>

#include "model/motion.h"
#include "core/util.h"
#include "io/npy.h"

namespace multiact {

static void put_string(std::string* o, const char* s) {
    *o += '"';
    for (const char* p = s; *p; p++) {
        const unsigned char c = (unsigned char)*p;
        if (c == '"') *o += "\\\"";
        else if (c == '\\') *o += "\\\\";
        else if (c == '\n') *o += "\\n";
        else if (c == '\t') *o += "\\t";
        else if (c == '\r') *o += "\\r";
        else if (c < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            *o += buf;
        } else {
            *o += (char)c;
        }
    }
    *o += '"';
}

// Shortest %.Ng (N = 1..9) that parses back to the same float.
static void put_float(std::string* o, float v) {
    char buf[32];
    for (int digits = 1; digits <= 9; digits++) {
        std::snprintf(buf, sizeof buf, "%.*g", digits, (double)v);
        if (std::strtof(buf, nullptr) == v) break;
    }
    *o += buf;
}

multiact_status joints_json(const float* joints, int32_t n_samples, int32_t n_frames, const char* const* prompts,
                      const uint64_t* seeds, std::string* out, multiact_error* err) {
    if (!joints || !prompts || !out) return fail(err, MULTIACT_ERR_INVALID_ARG, "joints json: null argument");
    if (n_samples < 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "joints json: n_samples %d < 1", (int)n_samples);
    if (n_frames < 1 || n_frames > 1000000)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "joints json: n_frames %d is out of range", (int)n_frames);
    const size_t per = (size_t)n_frames * N_JOINTS * 3;
    for (int32_t s = 0; s < n_samples; s++) {
        if (!prompts[s]) return fail(err, MULTIACT_ERR_INVALID_ARG, "joints json: prompt %d is null", (int)s);
        if (!utf8_valid(prompts[s], std::strlen(prompts[s])))
            return fail(err, MULTIACT_ERR_TEXT, "joints json: prompt %d is not valid UTF-8", (int)s);
        for (size_t i = 0; i < per; i++) {
            if (!std::isfinite(joints[s * per + i]))
                return fail(err, MULTIACT_ERR_INVALID_ARG, "joints json: sample %d frame %d joint %d is not finite", (int)s,
                            (int)(i / (N_JOINTS * 3)), (int)(i / 3 % N_JOINTS));
        }
    }
    std::string& o = *out;
    o.clear();
    o.reserve(per * n_samples * 11 + 1024);
    o += "{\"fps\":" + std::to_string(MULTIACT_FPS) + ",\"n_frames\":" + std::to_string(n_frames) + ",\"joint_names\":[";
    for (int j = 0; j < N_JOINTS; j++) {
        if (j) o += ',';
        put_string(&o, joint_names[j]);
    }
    o += "],\"samples\":[";
    for (int32_t s = 0; s < n_samples; s++) {
        if (s) o += ',';
        o += "{\"prompt\":";
        put_string(&o, prompts[s]);
        if (seeds) o += ",\"seed\":" + std::to_string((unsigned long long)seeds[s]);
        o += ",\"joints\":[";
        for (int32_t t = 0; t < n_frames; t++) {
            if (t) o += ',';
            o += '[';
            for (int j = 0; j < N_JOINTS; j++) {
                if (j) o += ',';
                const float* p = joints + s * per + ((size_t)t * N_JOINTS + j) * 3;
                o += '[';
                put_float(&o, p[0]);
                o += ',';
                put_float(&o, p[1]);
                o += ',';
                put_float(&o, p[2]);
                o += ']';
            }
            o += ']';
        }
        o += "]}";
    }
    o += "]}";
    return MULTIACT_OK;
}

multiact_status write_joints_json(const char* path, const float* joints, int32_t n_samples, int32_t n_frames,
                            const char* const* prompts, const uint64_t* seeds, multiact_error* err) {
    std::string doc;
    multiact_status st = joints_json(joints, n_samples, n_frames, prompts, seeds, &doc, err);
    if (st != MULTIACT_OK) return st;
    return write_file_atomic(path, doc.data(), doc.size(), err);
}

}  // namespace multiact
