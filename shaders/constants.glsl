#define INF uintBitsToFloat(0x7f800000u)
const float PI = 3.14159265358979;
// The largest finite float.
#define FLT_MAX uintBitsToFloat(0x7f7fffffu)
