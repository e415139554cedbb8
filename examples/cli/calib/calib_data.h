// calib_data.h — the calibration dataset D as an append-only CSV (one row per
// prompt × θ × seed), read back at start so an interrupted run resumes, and
// the pruning analysis output (near/far table, deviation-space scatter PNG).
//
// CSV columns: prompt,kind,token,word,cand,class,layer,tstop,seed,prefix,suffix,dual
//   kind "backbone" (token/cand/layer/tstop = -1) or "guided"; prompt and word
//   quoted with "" escaping; floats printed with 9 significant digits (exact).
#pragma once

#include <cstdio>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "multiact.hpp"

namespace cli {

struct calib_row {
    std::string prompt, kind, word, cls;
    int32_t  token = -1, cand = -1, layer = -1, tstop = -1;
    uint64_t seed = 0;
    float    prefix = 0, suffix = 0, dual = 0;
};

// (prompt, kind, token, layer, tstop, seed) identifies a row.
using calib_key = std::tuple<std::string, std::string, int32_t, int32_t, int32_t, uint64_t>;
inline calib_key key_of(const calib_row& r) { return calib_key{r.prompt, r.kind, r.token, r.layer, r.tstop, r.seed}; }

// Reads an existing CSV (a missing file is an empty dataset; a torn last line,
// as an interrupted write leaves it, is ignored). False with a message on a malformed file.
bool read_dataset(const std::string& path, std::map<calib_key, calib_row>* rows, std::string* why);
// Opens for appending, writing the header when the file is new or empty.
FILE* open_dataset(const std::string& path, std::string* why);
void  write_row(FILE* f, const calib_row& r);

// Pruning analysis over rows: k-means (k = 2) on dual (the distance to the
// origin of (prefix, suffix)), then per layer / token class / step the share in
// the near cluster: near when >= conf, far when <= 1 - conf, else ambiguous.
void print_prune_table(FILE* out, const std::vector<calib_row>& rows, double conf);
// Scatter of (prefix, suffix) coloured by layer, axes from 0.
multiact_status write_scatter_png(const std::string& path, const std::vector<calib_row>& rows, multiact_error* err);

}  // namespace cli
