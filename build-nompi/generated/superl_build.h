#define SUPERL_VERSION "8e02216-dirty"
#define SUPERL_CXX_FLAGS "-O3 -march=x86-64-v3 -g1 -fno-math-errno"
