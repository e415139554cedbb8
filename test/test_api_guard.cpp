// test_api_guard.cpp — the one exception guard of the C API (src/api/guard.h):
// std::bad_alloc becomes MULTIACT_ERR_OUT_OF_MEMORY, anything else
// MULTIACT_ERR_INTERNAL, each with a message naming the function; creators
// return null and leak nothing.
#include <doctest/doctest.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "api/guard.h"

TEST_CASE("api guard: exceptions become statuses with the function's name") {
    multiact_error err{};
    CHECK(multiact::guarded(&err, "multiact_x", [] { return MULTIACT_ERR_TEXT; }) == MULTIACT_ERR_TEXT);
    CHECK(multiact::guarded(&err, "multiact_x", []() -> multiact_status { throw std::bad_alloc(); }) ==
          MULTIACT_ERR_OUT_OF_MEMORY);
    CHECK(err.status == MULTIACT_ERR_OUT_OF_MEMORY);
    CHECK(std::string(err.message) == "multiact_x: out of memory");
    CHECK(multiact::guarded(&err, "multiact_y", []() -> multiact_status { throw std::runtime_error("bad state"); }) ==
          MULTIACT_ERR_INTERNAL);
    CHECK(std::string(err.message) == "multiact_y: internal error: bad state");
    CHECK(multiact::guarded(nullptr, "multiact_z", []() -> multiact_status { throw 7; }) == MULTIACT_ERR_INTERNAL);
    CHECK(multiact::guarded(&err, "multiact_z", []() -> multiact_status { throw 7; }) == MULTIACT_ERR_INTERNAL);
    CHECK(std::string(err.message).find("multiact_z") == 0);
    CHECK(MULTIACT_ERR_INTERNAL == 11);  // appended: the earlier values are stable
    CHECK(MULTIACT_STATUS_COUNT == 12);
}

TEST_CASE("api guard: creators give null on failure and the object on success") {
    multiact_error err{};
    int* p = multiact::guarded_new<int>(&err, "multiact_make", [](int** out) {
        std::unique_ptr<int> v(new int(5));
        throw std::bad_alloc();
        *out = v.release();  // never reached: the unique_ptr frees it
        return MULTIACT_OK;
    });
    CHECK(p == nullptr);
    CHECK(err.status == MULTIACT_ERR_OUT_OF_MEMORY);
    p = multiact::guarded_new<int>(&err, "multiact_make", [](int**) { return MULTIACT_ERR_IO; });
    CHECK(p == nullptr);
    p = multiact::guarded_new<int>(&err, "multiact_make", [](int** out) {
        *out = new int(9);
        return MULTIACT_OK;
    });
    REQUIRE(p != nullptr);
    CHECK(*p == 9);
    CHECK(err.status == MULTIACT_OK);
    CHECK(err.message[0] == '\0');
    delete p;
}
