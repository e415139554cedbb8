// test_pages.cpp — mapped weights handed back to the kernel (docs/memory.md):
// mact_file::release_pages keeps a mapping's bytes and leaves a heap copy
// alone; q8_0 generation and guidance give the same bits mapped (pages given
// back and read again) as read into memory, allocate nothing in the loop, and
// never read the sources of the packed matrices or DistilBERT's released layers.
#include <doctest/doctest.h>

#include <cstring>
#include <string>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

#include "io/mact.h"
#include "model/model.h"
#include "multiact.hpp"
#include "test_util.h"

namespace multiact_test {
uint64_t heap_allocations();  // test/alloc_hooks.cpp
}

using multiact_test::fixture;

namespace {

// Pages of [p, p + n) present in this process's page table (bit 63 of
// /proc/self/pagemap, readable without privileges) and the page count; -1 without pagemap.
long present_pages(const void* p, size_t n, long* pages) {
    *pages = 0;
    const int fd = open("/proc/self/pagemap", O_RDONLY);
    if (fd < 0) return -1;
    const uintptr_t ps = (uintptr_t)sysconf(_SC_PAGESIZE);
    const uintptr_t a = (uintptr_t)p & ~(ps - 1), e = ((uintptr_t)p + n + ps - 1) & ~(ps - 1);
    long present = 0;
    for (uintptr_t x = a; x < e; x += ps) {
        uint64_t v = 0;
        if (pread(fd, &v, sizeof v, (off_t)(x / ps * sizeof v)) != (ssize_t)sizeof v) {
            close(fd);
            return -1;
        }
        present += (long)(v >> 63);
        ++*pages;
    }
    close(fd);
    return present;
}

size_t matrix_bytes(const multiact::weight& W) { return (size_t)(W.rows * multiact::row_bytes(W.typ, W.cols)); }

// Present pages over the sources of every packed MDM matrix, and over DistilBERT's layer matrices.
void source_pages(const multiact_model* m, long* packed_present, long* packed_pages, long* bert_present, long* bert_pages) {
    *packed_present = *packed_pages = *bert_present = *bert_pages = 0;
    auto add = [](const multiact::weight& W, long* present, long* pages) {
        long n = 0;
        const long k = present_pages(W.data, matrix_bytes(W), &n);
        *present += k;
        *pages += n;
    };
    for (int l = 0; l < m->mdm.hp.n_layers; l++) {
        const multiact::mdm_layer& L = m->mdm.layers[l];
        for (const multiact::weight* w : {&L.sa_qkv, &L.sa_out, &L.ca_q, &L.ca_out, &L.lin1, &L.lin2})
            add(*w, packed_present, packed_pages);
    }
    for (int l = 0; l < m->bert.hp.n_layers; l++) {
        const multiact::bert_layer& L = m->bert.layers[l];
        for (const multiact::weight* w : {&L.q, &L.k, &L.v, &L.o, &L.lin1, &L.lin2}) add(*w, bert_present, bert_pages);
    }
}

struct outputs {
    std::vector<float> plain1, plain2, guided1, guided2;
    uint64_t loop_allocs = 0;
};

int count_allocs(int32_t, int32_t, void* u) {
    static_cast<std::vector<uint64_t>*>(u)->push_back(multiact_test::heap_allocations());
    return 0;
}

// Two plain generations of one seed, a guided one, then (all) a new session
// (its transposed weights built again from the file) and the guided one again.
outputs run_all(const multiact_model* m, bool all) {
    outputs o;
    const char* prompt = "a person walks backward while waving his right hand";
    const uint64_t seed = 7;
    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = 2;
    sp.max_frames = 16;
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 16;
    multiact_guidance_params g = multiact_guidance_default_params();
    g.mode = MULTIACT_MODE_FIXED;
    g.layer = 5;
    g.tstop = 47;
    g.tokens[0] = 4;
    multiact_error err{};
    const size_t n = (size_t)gp.n_frames * MULTIACT_N_FEATURES;
    o.plain1.assign(n, 0.0f);
    o.plain2.assign(n, 1.0f);
    o.guided1.assign(n, 0.0f);
    o.guided2.assign(n, 1.0f);
    multiact_session* s = multiact_session_create(m, &sp, &err);
    REQUIRE_MESSAGE(s != nullptr, err.message);
    REQUIRE(multiact_generate(s, &prompt, &seed, 1, &gp, o.plain1.data(), nullptr, &err) == MULTIACT_OK);
    if (all) REQUIRE(multiact_generate(s, &prompt, &seed, 1, &gp, o.plain2.data(), nullptr, &err) == MULTIACT_OK);
    std::vector<uint64_t> at;
    at.reserve(64);
    multiact_generate_params gpa = gp;
    gpa.progress = count_allocs;
    gpa.progress_user = &at;
    REQUIRE_MESSAGE(multiact_generate_guided(s, &prompt, &seed, 1, &gpa, &g, o.guided1.data(), nullptr, &err) == MULTIACT_OK,
                    err.message);
    REQUIRE(at.size() == 50);
    o.loop_allocs = at.back() - at.front();  // steps 49 and 48 are guided, inside this window
    multiact_session_free(s);
    if (!all) return o;
    s = multiact_session_create(m, &sp, &err);
    REQUIRE_MESSAGE(s != nullptr, err.message);
    REQUIRE(multiact_generate_guided(s, &prompt, &seed, 1, &gp, &g, o.guided2.data(), nullptr, &err) == MULTIACT_OK);
    multiact_session_free(s);
    return o;
}

}  // namespace

TEST_CASE("mact: release_pages gives a mapping's pages back and keeps its bytes; a heap copy is left alone") {
    multiact::mact_file mapped, heap;
    multiact_error err{};
    const std::string path = fixture("mdm/full_q8_0.mact");
    REQUIRE_MESSAGE(mapped.open(path.c_str(), true, true, &err) == MULTIACT_OK, err.message);
    REQUIRE_MESSAGE(heap.open(path.c_str(), false, true, &err) == MULTIACT_OK, err.message);
    CHECK(mapped.mapped());
    CHECK_FALSE(heap.mapped());
    const multiact::mact_tensor* big = nullptr;
    for (const auto& t : mapped.tensors())
        if (!big || t.nbytes > big->nbytes) big = &t;
    REQUIRE(big != nullptr);
    REQUIRE(big->nbytes > (1u << 20));
    const multiact::mact_tensor* copy = heap.find(big->name.c_str());
    REQUIRE(copy != nullptr);
    REQUIRE(std::memcmp(big->data, copy->data, big->nbytes) == 0);  // reads every page of both

    long pages = 0;
    const long before = present_pages(big->data, big->nbytes, &pages);
    const size_t released = mapped.release_pages(big->data, big->nbytes);
    // Whole pages inside the tensor only: at most one page short at each end.
    const size_t ps = (size_t)sysconf(_SC_PAGESIZE);
    CHECK(released <= big->nbytes);
    CHECK(released + 2 * ps >= big->nbytes);
    if (before >= 0) {
        long n = 0;
        const long after = present_pages(big->data, big->nbytes, &n);
        MESSAGE("tensor ", big->name, ": ", before, " of ", pages, " pages present after reading, ", after, " after release_pages");
        CHECK(before == pages);
        CHECK(after <= 2);
    } else {
        MESSAGE("no /proc/self/pagemap: page presence not checked");
    }
    CHECK(std::memcmp(big->data, copy->data, big->nbytes) == 0);  // faulted in again from the file, the same bytes

    // A heap copy keeps its pages; ranges outside the mapping and empty ones release nothing.
    std::vector<uint8_t> before_bytes(static_cast<const uint8_t*>(copy->data), static_cast<const uint8_t*>(copy->data) + copy->nbytes);
    CHECK(heap.release_pages(copy->data, copy->nbytes) == 0);
    CHECK(std::memcmp(copy->data, before_bytes.data(), copy->nbytes) == 0);
    CHECK(mapped.release_pages(before_bytes.data(), before_bytes.size()) == 0);
    CHECK(mapped.release_pages(big->data, 0) == 0);
    CHECK(mapped.release_pages(nullptr, 4096) == 0);
    CHECK(mapped.release_pages(mapped.base(), (size_t)mapped.file_size() + 1) == 0);
}

TEST_CASE("api: q8_0 generation and guidance give the same bits mapped (pages given back, read again) and read into memory") {
    multiact_error err{};
    const std::string path = fixture("mdm/full_q8_0.mact");
    multiact_model_params mp = multiact_model_default_params();
    multiact_model* mapped = multiact_model_load(path.c_str(), &mp, &err);
    REQUIRE_MESSAGE(mapped != nullptr, err.message);
    mp.use_mmap = 0;
    multiact_model* heap = multiact_model_load(path.c_str(), &mp, &err);
    REQUIRE_MESSAGE(heap != nullptr, err.message);
    REQUIRE(mapped->file.mapped());

    long pk0, pkn, bt0, btn;
    source_pages(mapped, &pk0, &pkn, &bt0, &btn);
    const outputs a = run_all(mapped, true);
    long pk1, pkn1, bt1, btn1;
    source_pages(mapped, &pk1, &pkn1, &bt1, &btn1);
    const outputs b = run_all(heap, false);

    const size_t bytes = a.plain1.size() * sizeof(float);
    CHECK(std::memcmp(a.plain1.data(), a.plain2.data(), bytes) == 0);  // DistilBERT read again after its pages went back
    CHECK(std::memcmp(a.guided1.data(), a.guided2.data(), bytes) == 0);
    CHECK(std::memcmp(a.plain1.data(), a.guided1.data(), bytes) != 0);  // guidance moved the motion
    CHECK(std::memcmp(a.plain1.data(), b.plain1.data(), bytes) == 0);
    CHECK(std::memcmp(a.guided1.data(), b.guided1.data(), bytes) == 0);
    CHECK(a.loop_allocs == 0);
    CHECK(b.loop_allocs == 0);

    if (pk0 < 0) {
        MESSAGE("no /proc/self/pagemap: page presence not checked");
    } else {
        MESSAGE("mapped q8_0 twin, pages present of the packed matrices' sources: ", pk0, " of ", pkn, " after load, ", pk1,
                " after the runs; of DistilBERT's layer matrices: ", bt0, " of ", btn, " after load, ", bt1, " after the runs");
        // A read of a neighbouring tensor maps up to 16 pages around it (the kernel's
        // fault-around), so a few pages come back; a reader of the sources would map them all.
        CHECK(bt0 * 4 < btn);
        CHECK(bt1 * 4 < btn);
        if (mapped->mdm.layers[0].pk_lin1) {  // the active backend packs q8_0
            CHECK(pk0 * 4 < pkn);
            CHECK(pk1 * 4 < pkn);
        }
    }
    multiact_model_free(mapped);
    multiact_model_free(heap);
}
