/* c_api.c — multiact.hpp used from C99: load the small MDM twin, tokenize,
 * generate a few frames, check an argument error, free. Exit status 0 = pass.
 *   gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -I. -c test/c_api.c
 *   g++ c_api.o build/libmultiact.a -pthread            (g++ links the C++ runtime)
 *   MULTIACT_FIXTURES=build/fixtures ./c_api */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "multiact.hpp"

static int failures = 0, checks = 0;

#define CHECK(cond)                                                   \
    do {                                                              \
        checks++;                                                     \
        if (!(cond)) {                                                \
            failures++;                                               \
            fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond); \
        }                                                             \
    } while (0)

enum { T = 8 };

int main(void) {
    const char* dir = getenv("MULTIACT_FIXTURES");
    char path[1024];
    multiact_error err;
    multiact_model* m;
    multiact_session* s;
    multiact_session_params sp;
    multiact_generate_params gp;
    multiact_model_info info;
    int32_t ids[64], widx[64], n = 0, at = -1, i;
    const char* prompt = "a person walks forward";
    uint64_t seed = 7;
    static float feats[T * MULTIACT_N_FEATURES], joints[T * MULTIACT_N_JOINTS * 3], again[T * MULTIACT_N_JOINTS * 3],
        from_feats[T * MULTIACT_N_JOINTS * 3];

    snprintf(path, sizeof path, "%s/mdm/small_f32.mact", dir ? dir : "build/fixtures");
    m = multiact_model_load(path, NULL, &err);
    if (!m) {
        fprintf(stderr, "cannot load %s: %s\n", path, err.message);
        return 1;
    }
    CHECK(multiact_model_get_info(m, &info) == MULTIACT_OK);
    CHECK(info.diffusion_steps == 50);

    /* Tokens: [CLS] … [SEP], word indices -1 at both ends, and the word query. */
    CHECK(multiact_tokenize(m, prompt, ids, widx, 64, &n, &err) == MULTIACT_OK);
    CHECK(n >= 6);
    CHECK(strcmp(multiact_token_text(m, ids[0]), "[CLS]") == 0);
    CHECK(strcmp(multiact_token_text(m, ids[n - 1]), "[SEP]") == 0);
    CHECK(widx[0] == -1 && widx[n - 1] == -1);
    CHECK(multiact_find_word(m, prompt, "walks", &at, &err) == MULTIACT_OK);
    CHECK(at >= 1 && at < n - 1 && widx[at] == 2);  /* "a"=0 "person"=1 "walks"=2 */
    CHECK(multiact_find_word(m, prompt, "jumps", &at, &err) == MULTIACT_OK && at == -1);
    CHECK(multiact_find_word(m, prompt, "two words", &at, &err) == MULTIACT_ERR_INVALID_ARG);

    sp = multiact_session_default_params();
    sp.max_frames = T;
    s = multiact_session_create(m, &sp, &err);
    if (!s) {
        fprintf(stderr, "cannot create a session: %s\n", err.message);
        multiact_model_free(m);
        return 1;
    }
    gp = multiact_generate_default_params();
    gp.n_frames = T;
    CHECK(multiact_generate(s, &prompt, &seed, 1, &gp, feats, joints, &err) == MULTIACT_OK);
    CHECK(multiact_generate(s, &prompt, &seed, 1, &gp, NULL, again, &err) == MULTIACT_OK);
    CHECK(memcmp(joints, again, sizeof joints) == 0); /* same seed, same motion */
    /* The joints are recover_from_ric of the features; the root height is feature 3. */
    CHECK(multiact_features_to_joints(feats, T, from_feats, &err) == MULTIACT_OK);
    CHECK(memcmp(joints, from_feats, sizeof joints) == 0);
    for (i = 0; i < T; i++) {
        CHECK(isfinite(joints[i * MULTIACT_N_JOINTS * 3 + 1]));
        CHECK(joints[i * MULTIACT_N_JOINTS * 3 + 1] == feats[i * MULTIACT_N_FEATURES + 3]);
    }
    CHECK(strcmp(multiact_joint_name(15), "head") == 0);
    CHECK(multiact_joint_parent(15) == 12 && multiact_joint_parent(0) == -1);

    /* A bad argument: a status and a message that names it. */
    gp.n_frames = 0;
    CHECK(multiact_generate(s, &prompt, &seed, 1, &gp, feats, NULL, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(err.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(strstr(err.message, "n_frames") != NULL);
    CHECK(multiact_session_create(NULL, NULL, &err) == NULL && err.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(strcmp(multiact_status_string(MULTIACT_ERR_INTERNAL), "internal error") == 0);
    /* An enum value outside its constants, which C allows: rejected by name. */
    CHECK(multiact_joints_to_rotations(joints, 1, (multiact_skeleton)7, NULL, NULL, NULL, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(strstr(err.message, "skeleton 7") != NULL);

    multiact_session_free(s);
    multiact_model_free(m);
    multiact_session_free(NULL);
    multiact_model_free(NULL);
    printf("c_api: %d checks, %d failed\n", checks, failures);
    return failures ? 1 : 0;
}
