// timeline_plan.cpp — from a timeline to the crops of one denoiser batch and
// the pieces that stitch them (docs/timeline.md §2), after nv-tlabs/stmc
// src/stmc.py: cut_unique_intervals, sinc_heuristic, create_body_parts_timeline,
// extend_timelines, get_transitions_info, process_timeline; the baselines after
// mtt/create_baselines.py (collapse_to_onetext, collapse_to_singletrack).
#include <algorithm>
#include <set>

#include "timeline/timeline.h"

namespace multiact {

namespace {

struct tl_span {
    int32_t index, start, end;  // interval index, frames [start, end)
};

int tl_popcount5(uint32_t m) {
    int n = 0;
    for (int p = 0; p < TL_PARTS; p++) n += (m >> p) & 1;
    return n;
}

std::vector<int32_t> tl_cut_points(const tl_timeline& tl) {
    std::set<int32_t> pts;
    for (const tl_interval& v : tl.iv) {
        pts.insert(v.start);
        pts.insert(v.end);
    }
    return std::vector<int32_t>(pts.begin(), pts.end());
}

// Indices of the intervals tl_covering [l, r), in timeline order.
std::vector<int32_t> tl_covering(const tl_timeline& tl, int32_t l, int32_t r) {
    std::vector<int32_t> out;
    for (int32_t i = 0; i < (int32_t)tl.iv.size(); i++)
        if (tl.iv[i].start <= l && r <= tl.iv[i].end) out.push_back(i);
    return out;
}

// SINC: the interval with legs (else the most parts; ties: the first given,
// where STMC shuffles) is the base and gets the whole body; the others, most
// parts first, take the parts they name. owner[p] = interval index.
void tl_sinc_assign(const tl_timeline& tl, const std::vector<int32_t>& idx, int32_t owner[TL_PARTS]) {
    std::vector<int32_t> cand;
    for (int32_t i : idx)
        if (tl.iv[i].parts & (1u << TL_LEGS)) cand.push_back(i);
    if (cand.empty()) cand = idx;
    auto more_parts = [&](int32_t a, int32_t b) { return tl_popcount5(tl.iv[a].parts) > tl_popcount5(tl.iv[b].parts); };
    std::stable_sort(cand.begin(), cand.end(), more_parts);
    const int32_t base = cand[0];
    for (int p = 0; p < TL_PARTS; p++) owner[p] = base;
    std::vector<int32_t> others;
    for (int32_t i : idx)
        if (i != base) others.push_back(i);
    std::stable_sort(others.begin(), others.end(), more_parts);
    for (int32_t i : others)
        for (int p = 0; p < TL_PARTS; p++)
            if (tl.iv[i].parts & (1u << p)) owner[p] = i;
}

tl_timeline tl_shifted(const tl_timeline& tl) {
    int32_t m = tl.iv[0].start;
    for (const tl_interval& v : tl.iv) m = std::min(m, v.start);
    tl_timeline out = tl;
    for (tl_interval& v : out.iv) {
        v.start -= m;
        v.end -= m;
    }
    return out;
}

// One sentence for the whole timeline: the intervals that follow each other
// (sorted by start, each starting at or after the previous one's end) joined by
// " and then ", the overlapping ones added with " while " (create_baselines.py
// writes texts[0] and then texts[1] while texts[2] for MTT's layout).
tl_timeline tl_collapse_onetext(const tl_timeline& tl, int32_t max_window) {
    std::vector<int32_t> order(tl.iv.size());
    for (size_t i = 0; i < order.size(); i++) order[i] = (int32_t)i;
    std::stable_sort(order.begin(), order.end(), [&](int32_t a, int32_t b) { return tl.iv[a].start < tl.iv[b].start; });
    std::string chain, whiles;
    int32_t chain_end = -1, total = 0;
    for (int32_t i : order) {
        const tl_interval& v = tl.iv[i];
        total = std::max(total, v.end);
        if (chain_end < 0 || v.start >= chain_end) {
            chain += (chain.empty() ? "" : " and then ") + v.text;
            chain_end = v.end;
        } else {
            whiles += " while " + v.text;
        }
    }
    tl_interval one;
    one.text = chain + whiles;
    one.start = 0;
    one.end = std::min(total, max_window);  // MDM's longest motion, as create_baselines.py's min(duration, 9.8)
    one.start_s = 0;
    one.end_s = one.end / (double)MULTIACT_FPS;
    one.parts = TL_ALL_PARTS;
    tl_timeline out;
    out.iv.push_back(one);
    return out;
}

// One track: every cut piece gets the texts active there joined by " while "
// and the union of their parts (DiffCollage on a single track).
tl_timeline tl_collapse_singletrack(const tl_timeline& tl) {
    const std::vector<int32_t> pts = tl_cut_points(tl);
    tl_timeline out;
    for (size_t k = 0; k + 1 < pts.size(); k++) {
        const std::vector<int32_t> idx = tl_covering(tl, pts[k], pts[k + 1]);
        if (idx.empty()) continue;  // a gap: reported by the plan
        tl_interval v;
        v.start = pts[k];
        v.end = pts[k + 1];
        v.start_s = v.start / (double)MULTIACT_FPS;
        v.end_s = v.end / (double)MULTIACT_FPS;
        for (int32_t i : idx) {
            v.text += (v.text.empty() ? "" : " while ") + tl.iv[i].text;
            v.parts |= tl.iv[i].parts;
        }
        out.iv.push_back(v);
    }
    return out;
}

}  // namespace

multiact_status tl_make_plan(const tl_timeline& input, tl_mode mode, int32_t overlap, int32_t window, int32_t max_window,
                             tl_plan* plan, multiact_error* err) {
    if (input.iv.empty()) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: no interval");
    if (mode < TL_STMC || mode > TL_SINGLETRACK) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: mode %d unknown", (int)mode);
    if (overlap < 0 || overlap > max_window)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: overlap of %d frames outside 0..%d", (int)overlap, (int)max_window);
    if (window < -1 || window > max_window)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: window of %d frames outside -1..%d", (int)window, (int)max_window);
    const tl_timeline base = tl_shifted(input);
    const tl_timeline tl = mode == TL_ONETEXT ? tl_collapse_onetext(base, max_window)
                         : mode == TL_SINGLETRACK ? tl_collapse_singletrack(base) : base;
    const int32_t n_texts = (int32_t)tl.iv.size();
    int32_t max_t = 0;
    for (const tl_interval& v : tl.iv) max_t = std::max(max_t, v.end);
    if (max_t > TL_MAX_FRAMES)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: %d frames, at most %d", (int)max_t, (int)TL_MAX_FRAMES);

    // Step 1: cut at every boundary; each piece gets its owners by SINC.
    const std::vector<int32_t> pts = tl_cut_points(tl);
    std::vector<tl_span> bp[TL_PARTS];
    for (size_t k = 0; k + 1 < pts.size(); k++) {
        const std::vector<int32_t> idx = tl_covering(tl, pts[k], pts[k + 1]);
        if (idx.empty())
            return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: no interval covers %.2f s to %.2f s (fill the gap)",
                        pts[k] / (double)MULTIACT_FPS, pts[k + 1] / (double)MULTIACT_FPS);
        int32_t owner[TL_PARTS];
        tl_sinc_assign(tl, idx, owner);
        for (int p = 0; p < TL_PARTS; p++) {
            // Consecutive pieces of the same interval merge into one span.
            if (!bp[p].empty() && bp[p].back().index == owner[p])
                bp[p].back().end = pts[k + 1];
            else
                bp[p].push_back(tl_span{owner[p], pts[k], pts[k + 1]});
        }
    }

    tl_plan out;
    out.n_frames = max_t;
    out.planned = tl;
    out.owner.assign((size_t)max_t * TL_PARTS, -1);
    for (int p = 0; p < TL_PARTS; p++)
        for (const tl_span& s : bp[p])
            for (int32_t f = s.start; f < s.end; f++) out.owner[(size_t)f * TL_PARTS + p] = s.index;

    // Step 2: extend by half the overlap on each side (STMC: left = overlap // 2).
    const int32_t ol = overlap / 2, orr = overlap - overlap / 2;
    auto lo = [&](int32_t f) { return std::max(f - ol, 0); };
    auto hi = [&](int32_t f) { return std::min(f + orr, max_t); };
    for (int32_t i = 0; i < n_texts; i++) {
        const tl_interval& v = tl.iv[i];
        tl_crop c;
        c.start = lo(v.start);
        c.len = hi(v.end) - c.start;
        c.text = i;
        if (c.len > max_window)
            return fail(err, MULTIACT_ERR_INVALID_ARG,
                        "timeline interval '%s' (%.2f s to %.2f s) needs a crop of %d frames with the %d-frame overlap; the "
                        "model takes at most %d (%.1f s): split it",
                        v.text.c_str(), v.start / (double)MULTIACT_FPS, v.end / (double)MULTIACT_FPS, (int)c.len,
                        (int)overlap, (int)max_window, max_window / (double)MULTIACT_FPS);
        out.crops.push_back(c);
        out.texts.push_back(v.text);
    }
    // Step 3: one unconditional crop around every inner boundary; the parts that change owner there.
    for (size_t k = 1; k + 1 < pts.size(); k++) {
        const int32_t x = pts[k];
        uint32_t parts = 0;
        for (int p = 0; p < TL_PARTS; p++)
            for (const tl_span& s : bp[p])
                if (s.start == x) parts |= 1u << p;
        if (!parts) continue;  // cannot happen for a valid timeline (docs/timeline.md §2)
        tl_crop c;
        c.start = lo(x);
        c.len = hi(x) - c.start;
        c.text = -1;
        if (c.len < 1) continue;  // overlap 0: no transition crop
        const int32_t ci = (int32_t)out.crops.size();
        out.crops.push_back(c);
        out.n_transitions++;
        for (int p = 0; p < TL_PARTS; p++)
            if (parts & (1u << p)) out.pieces.push_back(tl_piece{p, ci, c.start, c.start + c.len, 0, -1});
    }
    // Text pieces first per part (time order), then that part's transitions (STMC's order of sums).
    std::vector<tl_piece> ordered;
    for (int p = 0; p < TL_PARTS; p++) {
        for (const tl_span& s : bp[p]) {
            const tl_crop& c = out.crops[s.index];
            const int32_t a = lo(s.start), b = hi(s.end);
            ordered.push_back(tl_piece{p, s.index, a, b, a - c.start, 1});
        }
        for (const tl_piece& q : out.pieces)
            if (q.part == p) ordered.push_back(q);
    }
    out.pieces.swap(ordered);

    int32_t longest = 0;
    for (const tl_crop& c : out.crops) longest = std::max(longest, c.len);
    out.window = window > 0 ? std::max(window, longest) : longest;
    if (out.window > max_window)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: window of %d frames, the model takes at most %d", (int)out.window,
                    (int)max_window);
    // The batch: one group of equal windows, or (window -1) crops sorted by length, equal lengths together.
    const int32_t B = (int32_t)out.crops.size();
    std::vector<int32_t> order(B);
    for (int32_t k = 0; k < B; k++) order[k] = k;
    if (window < 0)
        std::stable_sort(order.begin(), order.end(), [&](int32_t a, int32_t b) { return out.crops[a].len > out.crops[b].len; });
    out.slot.assign(B, 0);
    out.win.assign(B, 0);
    out.off.assign(B, 0);
    out.buffer_frames = max_t;
    for (int32_t i = 0; i < B; i++) {
        const int32_t k = order[i];
        out.slot[k] = i;
        out.win[k] = window < 0 ? out.crops[k].len : out.window;
        out.off[k] = out.batch_rows;
        out.batch_rows += out.win[k];
        out.buffer_frames = std::max(out.buffer_frames, out.crops[k].start + out.win[k]);
        if (out.groups.empty() || out.groups.back().len != out.win[k])
            out.groups.push_back(tl_group{i, 0, out.win[k]});
        out.groups.back().count++;
    }
    *plan = std::move(out);
    return MULTIACT_OK;
}

}  // namespace multiact
