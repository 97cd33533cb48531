// LD_PRELOAD shim for bench/open3d_raycast.py only (never linked into cadinspect).
//
// Open3D 0.16's RaycastingScene::CastRays sets every ray's mask to 0. Open3D's own
// builds bundle an Embree without ray masks, where the field is ignored; Debian's
// python3-open3d links Debian's libembree3, which has ray masks compiled in, so every
// ray misses every geometry (default geometry mask 0xFFFFFFFF & 0 == 0) and cast_rays
// returns inf everywhere. This shim interposes rtcIntersect1M, sets each ray's mask
// to all ones and calls the real function: one extra pass over the rays, otherwise
// Open3D's code path unchanged.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <embree3/rtcore.h>
#include <stddef.h>
#include <stdlib.h>

typedef void (*Intersect1M)(RTCScene, struct RTCIntersectContext*, struct RTCRayHit*, unsigned int,
                            size_t);

void rtcIntersect1M(RTCScene scene, struct RTCIntersectContext* context, struct RTCRayHit* rays,
                    unsigned int count, size_t stride) {
  static Intersect1M real = NULL;
  if (real == NULL) {
    // Python opens extension modules RTLD_LOCAL, so RTLD_NEXT cannot see Embree: ask
    // the library itself (already loaded by libOpen3D).
    void* embree = dlopen("libembree3.so.3", RTLD_NOW);
    if (embree != NULL) real = (Intersect1M)dlsym(embree, "rtcIntersect1M");
    if (real == NULL) abort();
  }
  char* bytes = (char*)rays;
  for (unsigned int i = 0; i < count; ++i) ((struct RTCRayHit*)(bytes + i * stride))->ray.mask = ~0u;
  real(scene, context, rays, count, stride);
}
