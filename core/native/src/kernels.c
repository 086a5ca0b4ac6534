/* Hot kernels of Tetra Convexify. Plain C99, libc only, no Python C-API: called through
 * ctypes on numpy buffers, so one binary serves every Python and numpy version.
 *   scc.c           strongly connected components (Tarjan), connected components
 *   sort.c          the per-view visibility sort
 *   triangles.c     triangle primitives of the convexification (bit-equal to numpy)
 *   tet_pairs.c     the exact visibility relation of two tets
 *   group_pairs.c   that relation among the boundary tets of a view's cyclic groups
 *   order_groups.c  the order of those groups' tets
 *   merging.c       the convexity test of merging two cells across a cut
 *   convexity.c     the exact convexity test of every cell (float filter)
 *
 * Graph layout shared by the kernels (built once per sort graph, see core/native):
 *   ptr  (n+1) int32   half-edges of node u are he[ptr[u]] .. he[ptr[u+1]-1]
 *   he   (2*m) int32   pairs (other, code): code = iface*2 + (u is the iface's dst),
 *                      so one 8-byte fetch gives the neighbour and the interface.
 * The plane of interface i is plane[4i..4i+3]: unit normal src -> dst and offset.
 *
 * Every function returns >= 0 on success, a negative TC_E* code on failure.
 */
/* One translation unit: the parts below share their static helpers (a unity build),
 * in this order because later parts use earlier ones. */
#include "common.h"

TC_API int32_t tc_abi_version(void) { return TC_ABI; }

#include "scc.c"
#include "sort.c"
#include "triangles.c"
#include "tet_pairs.c"
#include "group_pairs.c"
#include "order_groups.c"
#include "merging.c"
#include "convexity.c"
