/* How to prefix internal symbols */
#ifdef CASADI_CODEGEN_PREFIX
  #define CASADI_NAMESPACE_CONCAT(NS, ID) _CASADI_NAMESPACE_CONCAT(NS, ID)
  #define _CASADI_NAMESPACE_CONCAT(NS, ID) NS ## ID
  #define CASADI_PREFIX(ID) CASADI_NAMESPACE_CONCAT(CODEGEN_PREFIX, ID)
#else
  #define CASADI_PREFIX(ID) block_laws_ ## ID
#endif

#include <math.h>

#ifndef casadi_real
#define casadi_real double
#endif

#ifndef casadi_int
#define casadi_int long long int
#endif

/* Add prefix to internal symbols */
#define casadi_f0 CASADI_PREFIX(f0)
#define casadi_f1 CASADI_PREFIX(f1)
#define casadi_s0 CASADI_PREFIX(s0)
#define casadi_s1 CASADI_PREFIX(s1)
#define casadi_s2 CASADI_PREFIX(s2)
#define casadi_s3 CASADI_PREFIX(s3)
#define casadi_sq CASADI_PREFIX(sq)

/* Symbol visibility in DLLs */
#ifndef CASADI_SYMBOL_EXPORT
  #if defined(_WIN32) || defined(__WIN32__) || defined(__CYGWIN__)
    #if defined(STATIC_LINKED)
      #define CASADI_SYMBOL_EXPORT
    #else
      #define CASADI_SYMBOL_EXPORT __declspec(dllexport)
    #endif
  #elif defined(__GNUC__) && defined(GCC_HASCLASSVISIBILITY)
    #define CASADI_SYMBOL_EXPORT __attribute__ ((visibility ("default")))
  #else
    #define CASADI_SYMBOL_EXPORT
  #endif
#endif

casadi_real casadi_sq(casadi_real x) { return x*x;}

/* Configuration this file was compiled with */
CASADI_SYMBOL_EXPORT void block_laws_casadi_version(int* major, int* minor, int* patch) {
  *major = 3;
  *minor = 8;
  *patch = 2;
}
CASADI_SYMBOL_EXPORT int block_laws_casadi_int_size(void) { return (int) sizeof(casadi_int); }
CASADI_SYMBOL_EXPORT int block_laws_casadi_real_size(void) { return (int) sizeof(casadi_real); }

static const casadi_int casadi_s0[3] = {4, 1, 1};
static const casadi_int casadi_s1[3] = {2, 1, 1};
static const casadi_int casadi_s2[3] = {8, 1, 1};
static const casadi_int casadi_s3[3] = {6, 1, 1};

/* arm2_tracking_uc:(i0[4],i1[2],i2[8],i3[8],i4[8],i5[6],i6[2],i7[2],i8[2],i9[2],i10[2])->(o0[2]) */
static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  casadi_real a00, a01, a02, a03, a04, a05, a06, a07, a08, a09, a10, a11;
  casadi_real a12, a13, a14, a15, a16, a17, a18, a19, a20, a21, a22, a23;
  casadi_real a24, a25, a26, a27, a28, a29, a30, a31, a32, a33, a34, a35;
  casadi_real a36, a37;
  a00=arg[6]? arg[6][0] : 0;
  a01=arg[7]? arg[7][0] : 0;
  a01=(a00*a01);
  a02=arg[1]? arg[1][0] : 0;
  a01=(a01*a02);
  a03=1.6666666666666667e+00;
  a04=arg[0]? arg[0][1] : 0;
  a05=cos(a04);
  a03=(a03+a05);
  a06=3.3333333333333331e-01;
  a07=(a06*a03);
  a08=5.0000000000000000e-01;
  a09=(a08*a05);
  a09=(a06+a09);
  a10=casadi_sq(a09);
  a07=(a07-a10);
  a03=(a03/a07);
  a10=(a06/a07);
  a11=(a10*a03);
  a12=(a09/a07);
  a13=casadi_sq(a12);
  a11=(a11-a13);
  a13=(a03/a11);
  a14=arg[2]? arg[2][3] : 0;
  a15=arg[5]? arg[5][0] : 0;
  a16=sin(a04);
  a17=(a08*a16);
  a18=arg[0]? arg[0][2] : 0;
  a19=(2.*a18);
  a20=arg[0]? arg[0][3] : 0;
  a21=(a19*a20);
  a22=casadi_sq(a20);
  a21=(a21+a22);
  a22=(a17*a21);
  a23=1.4715000000000000e+01;
  a24=arg[0]? arg[0][0] : 0;
  a25=cos(a24);
  a25=(a23*a25);
  a22=(a22-a25);
  a25=4.9050000000000002e+00;
  a26=(a24+a04);
  a27=cos(a26);
  a27=(a25*a27);
  a22=(a22-a27);
  a28=1.0000000000000001e-01;
  a29=(a28*a18);
  a22=(a22-a29);
  a29=(a10*a22);
  a30=(a17*a18);
  a31=(a30*a18);
  a31=(a31+a27);
  a27=(a28*a20);
  a31=(a31+a27);
  a27=(a12*a31);
  a29=(a29+a27);
  a27=(a10*a02);
  a32=arg[1]? arg[1][1] : 0;
  a33=(a12*a32);
  a27=(a27-a33);
  a27=(a29+a27);
  a33=arg[2]? arg[2][2] : 0;
  a34=(a27-a33);
  a34=(a15*a34);
  a14=(a14-a34);
  a05=(a05*a20);
  a05=(a08*a05);
  a21=(a21*a05);
  a34=(2.*a27);
  a34=(a20*a34);
  a35=(a03*a32);
  a36=(a12*a02);
  a35=(a35-a36);
  a36=(a12*a22);
  a37=(a03*a31);
  a36=(a36+a37);
  a35=(a35-a36);
  a19=(a19*a35);
  a34=(a34+a19);
  a19=(2.*a20);
  a19=(a19*a35);
  a34=(a34+a19);
  a34=(a17*a34);
  a21=(a21+a34);
  a34=sin(a24);
  a34=(a34*a18);
  a23=(a23*a34);
  a21=(a21+a23);
  a26=sin(a26);
  a23=(a18+a20);
  a26=(a26*a23);
  a25=(a25*a26);
  a21=(a21+a25);
  a26=(a28*a27);
  a21=(a21-a26);
  a26=(a10*a21);
  a23=(a10/a07);
  a16=(a16*a20);
  a08=(a08*a16);
  a09=(a09*a08);
  a09=(2.*a09);
  a06=(a06*a16);
  a09=(a09-a06);
  a23=(a23*a09);
  a06=(a22*a23);
  a26=(a26-a06);
  a05=(a18*a05);
  a17=(a17*a27);
  a05=(a05+a17);
  a05=(a18*a05);
  a30=(a30*a27);
  a05=(a05+a30);
  a05=(a05-a25);
  a28=(a28*a35);
  a05=(a05+a28);
  a28=(a12*a05);
  a08=(a08/a07);
  a25=(a12/a07);
  a25=(a25*a09);
  a08=(a08+a25);
  a25=(a31*a08);
  a28=(a28-a25);
  a26=(a26+a28);
  a14=(a14-a26);
  a26=arg[2]? arg[2][1] : 0;
  a28=(a18-a26);
  a14=(a14-a28);
  a25=arg[5]? arg[5][2] : 0;
  a28=(a15*a28);
  a33=(a33-a28);
  a27=(a27-a33);
  a27=(a25*a27);
  a14=(a14-a27);
  a27=(a13*a14);
  a33=(a33-a29);
  a29=arg[2]? arg[2][0] : 0;
  a24=(a24-a29);
  a33=(a33-a24);
  a15=(a15*a24);
  a26=(a26-a15);
  a18=(a18-a26);
  a25=(a25*a18);
  a33=(a33-a25);
  a16=(a16/a07);
  a07=(a03/a07);
  a07=(a07*a09);
  a16=(a16+a07);
  a07=(a16/a11);
  a09=(a13/a11);
  a25=(a12*a08);
  a25=(2.*a25);
  a26=(a03*a23);
  a15=(a10*a16);
  a26=(a26+a15);
  a25=(a25-a26);
  a09=(a09*a25);
  a07=(a07+a09);
  a07=(a33*a07);
  a27=(a27-a07);
  a07=(a12/a11);
  a09=arg[2]? arg[2][7] : 0;
  a26=arg[5]? arg[5][1] : 0;
  a15=arg[2]? arg[2][6] : 0;
  a24=(a35-a15);
  a24=(a26*a24);
  a09=(a09-a24);
  a21=(a12*a21);
  a22=(a22*a08);
  a21=(a21-a22);
  a05=(a03*a05);
  a31=(a31*a16);
  a05=(a05-a31);
  a21=(a21+a05);
  a09=(a09+a21);
  a21=arg[2]? arg[2][5] : 0;
  a05=(a20-a21);
  a09=(a09-a05);
  a31=arg[5]? arg[5][3] : 0;
  a05=(a26*a05);
  a15=(a15-a05);
  a35=(a35-a15);
  a35=(a31*a35);
  a09=(a09-a35);
  a35=(a07*a09);
  a15=(a15+a36);
  a36=arg[2]? arg[2][4] : 0;
  a04=(a04-a36);
  a15=(a15-a04);
  a26=(a26*a04);
  a21=(a21-a26);
  a20=(a20-a21);
  a31=(a31*a20);
  a15=(a15-a31);
  a08=(a08/a11);
  a31=(a07/a11);
  a31=(a31*a25);
  a08=(a08+a31);
  a31=(a15*a08);
  a35=(a35-a31);
  a27=(a27+a35);
  a01=(a01+a27);
  a27=(a10*a18);
  a35=(a12*a20);
  a27=(a27-a35);
  a01=(a01-a27);
  a27=arg[5]? arg[5][4] : 0;
  a13=(a13*a33);
  a35=(a07*a15);
  a13=(a13+a35);
  a13=(a02-a13);
  a27=(a27*a13);
  a01=(a01-a27);
  a27=0.;
  a13=(a27<a02);
  a35=1.;
  a31=arg[9]? arg[9][0] : 0;
  a31=(a02/a31);
  a31=casadi_sq(a31);
  a31=(a35-a31);
  a31=(a13?a31:0);
  a13=(!a13);
  a21=arg[8]? arg[8][0] : 0;
  a02=(a02/a21);
  a02=casadi_sq(a02);
  a02=(a35-a02);
  a13=(a13?a02:0);
  a31=(a31+a13);
  a00=(a00*a31);
  a01=(a01/a00);
  if (res[0]!=0) res[0][0]=a01;
  a01=arg[6]? arg[6][1] : 0;
  a00=arg[7]? arg[7][1] : 0;
  a00=(a01*a00);
  a00=(a00*a32);
  a14=(a07*a14);
  a08=(a33*a08);
  a14=(a14-a08);
  a10=(a10/a11);
  a09=(a10*a09);
  a23=(a23/a11);
  a11=(a10/a11);
  a11=(a11*a25);
  a23=(a23+a11);
  a23=(a15*a23);
  a09=(a09-a23);
  a14=(a14+a09);
  a00=(a00+a14);
  a03=(a03*a20);
  a12=(a12*a18);
  a03=(a03-a12);
  a00=(a00-a03);
  a03=arg[5]? arg[5][5] : 0;
  a07=(a07*a33);
  a10=(a10*a15);
  a07=(a07+a10);
  a07=(a32-a07);
  a03=(a03*a07);
  a00=(a00-a03);
  a27=(a27<a32);
  a03=arg[9]? arg[9][1] : 0;
  a03=(a32/a03);
  a03=casadi_sq(a03);
  a03=(a35-a03);
  a03=(a27?a03:0);
  a27=(!a27);
  a07=arg[8]? arg[8][1] : 0;
  a32=(a32/a07);
  a32=casadi_sq(a32);
  a35=(a35-a32);
  a27=(a27?a35:0);
  a03=(a03+a27);
  a01=(a01*a03);
  a00=(a00/a01);
  if (res[0]!=0) res[0][1]=a00;
  return 0;
}

CASADI_SYMBOL_EXPORT int arm2_tracking_uc(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem){
  return casadi_f0(arg, res, iw, w, mem);
}

CASADI_SYMBOL_EXPORT int arm2_tracking_uc_checkout(void) {
  return 0;
}

CASADI_SYMBOL_EXPORT void arm2_tracking_uc_release(int mem) {
}

CASADI_SYMBOL_EXPORT void arm2_tracking_uc_incref(void) {
}

CASADI_SYMBOL_EXPORT void arm2_tracking_uc_decref(void) {
}

CASADI_SYMBOL_EXPORT casadi_int arm2_tracking_uc_n_in(void) { return 11;}

CASADI_SYMBOL_EXPORT casadi_int arm2_tracking_uc_n_out(void) { return 1;}

CASADI_SYMBOL_EXPORT casadi_real arm2_tracking_uc_default_in(casadi_int i) {
  switch (i) {
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* arm2_tracking_uc_name_in(casadi_int i) {
  switch (i) {
    case 0: return "i0";
    case 1: return "i1";
    case 2: return "i2";
    case 3: return "i3";
    case 4: return "i4";
    case 5: return "i5";
    case 6: return "i6";
    case 7: return "i7";
    case 8: return "i8";
    case 9: return "i9";
    case 10: return "i10";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* arm2_tracking_uc_name_out(casadi_int i) {
  switch (i) {
    case 0: return "o0";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* arm2_tracking_uc_sparsity_in(casadi_int i) {
  switch (i) {
    case 0: return casadi_s0;
    case 1: return casadi_s1;
    case 2: return casadi_s2;
    case 3: return casadi_s2;
    case 4: return casadi_s2;
    case 5: return casadi_s3;
    case 6: return casadi_s1;
    case 7: return casadi_s1;
    case 8: return casadi_s1;
    case 9: return casadi_s1;
    case 10: return casadi_s1;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* arm2_tracking_uc_sparsity_out(casadi_int i) {
  switch (i) {
    case 0: return casadi_s1;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT int arm2_tracking_uc_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 11;
  if (sz_res) *sz_res = 1;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = 0;
  return 0;
}

CASADI_SYMBOL_EXPORT int arm2_tracking_uc_work_bytes(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 11*sizeof(const casadi_real*);
  if (sz_res) *sz_res = 1*sizeof(casadi_real*);
  if (sz_iw) *sz_iw = 0*sizeof(casadi_int);
  if (sz_w) *sz_w = 0*sizeof(casadi_real);
  return 0;
}

/* arm2_constrained_uc:(i0[4],i1[2],i2[8],i3[8],i4[8],i5[6],i6[2],i7[2],i8[2],i9[2],i10[2])->(o0[2]) */
static int casadi_f1(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {
  casadi_real a00, a01, a02, a03, a04, a05, a06, a07, a08, a09, a10, a11;
  casadi_real a12, a13, a14, a15, a16, a17, a18, a19, a20, a21, a22, a23;
  casadi_real a24, a25, a26, a27, a28, a29, a30, a31, a32, a33, a34, a35;
  casadi_real a36, a37, a38, a39, a40, a41, a42, a43, a44, a45, a46, a47;
  casadi_real a48, a49, a50;
  a00=arg[6]? arg[6][0] : 0;
  a01=arg[7]? arg[7][0] : 0;
  a01=(a00*a01);
  a02=arg[1]? arg[1][0] : 0;
  a01=(a01*a02);
  a03=1.6666666666666667e+00;
  a04=arg[0]? arg[0][1] : 0;
  a05=cos(a04);
  a03=(a03+a05);
  a06=3.3333333333333331e-01;
  a07=(a06*a03);
  a08=5.0000000000000000e-01;
  a09=(a08*a05);
  a09=(a06+a09);
  a10=casadi_sq(a09);
  a07=(a07-a10);
  a03=(a03/a07);
  a10=(a06/a07);
  a11=(a10*a03);
  a12=(a09/a07);
  a13=casadi_sq(a12);
  a11=(a11-a13);
  a13=(a03/a11);
  a14=arg[2]? arg[2][3] : 0;
  a15=arg[2]? arg[2][1] : 0;
  a16=arg[3]? arg[3][1] : 0;
  a16=(a15-a16);
  a17=arg[2]? arg[2][0] : 0;
  a18=arg[3]? arg[3][0] : 0;
  a18=(a17-a18);
  a19=(a16/a18);
  a20=(2.*a19);
  a21=arg[2]? arg[2][2] : 0;
  a22=arg[3]? arg[3][2] : 0;
  a22=(a21-a22);
  a23=(a22/a18);
  a24=(a19/a18);
  a25=(a24*a16);
  a25=(a23-a25);
  a26=(a20*a25);
  a27=arg[4]? arg[4][1] : 0;
  a27=(a27-a15);
  a28=arg[4]? arg[4][0] : 0;
  a28=(a28-a17);
  a29=(a27/a28);
  a30=(2.*a29);
  a31=arg[4]? arg[4][2] : 0;
  a31=(a31-a21);
  a32=(a31/a28);
  a33=(a29/a28);
  a34=(a33*a27);
  a34=(a32-a34);
  a35=(a30*a34);
  a26=(a26+a35);
  a19=casadi_sq(a19);
  a29=casadi_sq(a29);
  a19=(a19+a29);
  a29=arg[10]? arg[10][0] : 0;
  a19=(a19+a29);
  a19=sqrt(a19);
  a29=(2.*a19);
  a26=(a26/a29);
  a35=arg[0]? arg[0][2] : 0;
  a36=(a35-a15);
  a37=(a26*a36);
  a38=arg[0]? arg[0][0] : 0;
  a17=(a38-a17);
  a39=(2.*a25);
  a39=(a25*a39);
  a40=arg[3]? arg[3][3] : 0;
  a40=(a14-a40);
  a40=(a40/a18);
  a23=(a23/a18);
  a23=(a23*a16);
  a40=(a40-a23);
  a25=(a25/a18);
  a23=(a24/a18);
  a23=(a23*a16);
  a25=(a25-a23);
  a25=(a16*a25);
  a24=(a24*a22);
  a25=(a25+a24);
  a40=(a40-a25);
  a20=(a20*a40);
  a39=(a39+a20);
  a20=(2.*a34);
  a20=(a34*a20);
  a40=arg[4]? arg[4][3] : 0;
  a40=(a40-a14);
  a40=(a40/a28);
  a32=(a32/a28);
  a32=(a32*a27);
  a40=(a40-a32);
  a34=(a34/a28);
  a32=(a33/a28);
  a32=(a32*a27);
  a34=(a34-a32);
  a34=(a27*a34);
  a33=(a33*a31);
  a34=(a34+a33);
  a40=(a40-a34);
  a30=(a30*a40);
  a20=(a20+a30);
  a39=(a39+a20);
  a39=(a39/a29);
  a29=(a26/a29);
  a20=(2.*a26);
  a29=(a29*a20);
  a39=(a39-a29);
  a39=(a17*a39);
  a37=(a37+a39);
  a39=(a36*a26);
  a29=arg[5]? arg[5][0] : 0;
  a29=(a29+a19);
  a19=sin(a04);
  a20=(a08*a19);
  a30=(2.*a35);
  a40=arg[0]? arg[0][3] : 0;
  a34=(a30*a40);
  a33=casadi_sq(a40);
  a34=(a34+a33);
  a33=(a20*a34);
  a31=1.4715000000000000e+01;
  a32=cos(a38);
  a32=(a31*a32);
  a33=(a33-a32);
  a32=4.9050000000000002e+00;
  a25=(a38+a04);
  a24=cos(a25);
  a24=(a32*a24);
  a33=(a33-a24);
  a22=1.0000000000000001e-01;
  a23=(a22*a35);
  a33=(a33-a23);
  a23=(a10*a33);
  a41=(a20*a35);
  a42=(a41*a35);
  a42=(a42+a24);
  a24=(a22*a40);
  a42=(a42+a24);
  a24=(a12*a42);
  a23=(a23+a24);
  a24=(a10*a02);
  a43=arg[1]? arg[1][1] : 0;
  a44=(a12*a43);
  a24=(a24-a44);
  a24=(a23+a24);
  a44=(a24-a21);
  a44=(a29*a44);
  a39=(a39+a44);
  a37=(a37+a39);
  a14=(a14-a37);
  a05=(a05*a40);
  a05=(a08*a05);
  a34=(a34*a05);
  a37=(2.*a24);
  a37=(a40*a37);
  a39=(a03*a43);
  a44=(a12*a02);
  a39=(a39-a44);
  a44=(a12*a33);
  a45=(a03*a42);
  a44=(a44+a45);
  a39=(a39-a44);
  a30=(a30*a39);
  a37=(a37+a30);
  a30=(2.*a40);
  a30=(a30*a39);
  a37=(a37+a30);
  a37=(a20*a37);
  a34=(a34+a37);
  a38=sin(a38);
  a38=(a38*a35);
  a31=(a31*a38);
  a34=(a34+a31);
  a25=sin(a25);
  a31=(a35+a40);
  a25=(a25*a31);
  a32=(a32*a25);
  a34=(a34+a32);
  a25=(a22*a24);
  a34=(a34-a25);
  a25=(a10*a34);
  a31=(a10/a07);
  a19=(a19*a40);
  a08=(a08*a19);
  a09=(a09*a08);
  a09=(2.*a09);
  a06=(a06*a19);
  a09=(a09-a06);
  a31=(a31*a09);
  a06=(a33*a31);
  a25=(a25-a06);
  a05=(a35*a05);
  a20=(a20*a24);
  a05=(a05+a20);
  a05=(a35*a05);
  a41=(a41*a24);
  a05=(a05+a41);
  a05=(a05-a32);
  a22=(a22*a39);
  a05=(a05+a22);
  a22=(a12*a05);
  a08=(a08/a07);
  a32=(a12/a07);
  a32=(a32*a09);
  a08=(a08+a32);
  a32=(a42*a08);
  a22=(a22-a32);
  a25=(a25+a22);
  a14=(a14-a25);
  a25=0.;
  a22=(a25<a17);
  a32=casadi_sq(a28);
  a41=casadi_sq(a17);
  a32=(a32-a41);
  a20=(1./a32);
  a32=(a20/a32);
  a28=(2.*a28);
  a28=(a28*a27);
  a27=(2.*a17);
  a27=(a27*a36);
  a28=(a28-a27);
  a32=(a32*a28);
  a32=(-a32);
  a32=(a22?a32:0);
  a28=(!a22);
  a06=casadi_sq(a18);
  a06=(a06-a41);
  a41=(1./a06);
  a06=(a41/a06);
  a18=(2.*a18);
  a18=(a18*a16);
  a18=(a18-a27);
  a06=(a06*a18);
  a06=(-a06);
  a06=(a28?a06:0);
  a32=(a32+a06);
  a32=(a17*a32);
  a22=(a22?a20:0);
  a28=(a28?a41:0);
  a22=(a22+a28);
  a28=(a22*a36);
  a32=(a32+a28);
  a14=(a14-a32);
  a32=arg[5]? arg[5][2] : 0;
  a26=(a17*a26);
  a36=(a29*a36);
  a26=(a26+a36);
  a21=(a21-a26);
  a24=(a24-a21);
  a24=(a32*a24);
  a14=(a14-a24);
  a24=(a13*a14);
  a21=(a21-a23);
  a22=(a22*a17);
  a21=(a21-a22);
  a29=(a29*a17);
  a15=(a15-a29);
  a35=(a35-a15);
  a32=(a32*a35);
  a21=(a21-a32);
  a19=(a19/a07);
  a07=(a03/a07);
  a07=(a07*a09);
  a19=(a19+a07);
  a07=(a19/a11);
  a09=(a13/a11);
  a32=(a12*a08);
  a32=(2.*a32);
  a15=(a03*a31);
  a29=(a10*a19);
  a15=(a15+a29);
  a32=(a32-a15);
  a09=(a09*a32);
  a07=(a07+a09);
  a07=(a21*a07);
  a24=(a24-a07);
  a07=(a12/a11);
  a09=arg[2]? arg[2][7] : 0;
  a15=arg[2]? arg[2][5] : 0;
  a29=arg[3]? arg[3][5] : 0;
  a29=(a15-a29);
  a17=arg[2]? arg[2][4] : 0;
  a22=arg[3]? arg[3][4] : 0;
  a22=(a17-a22);
  a23=(a29/a22);
  a26=(2.*a23);
  a36=arg[2]? arg[2][6] : 0;
  a28=arg[3]? arg[3][6] : 0;
  a28=(a36-a28);
  a41=(a28/a22);
  a20=(a23/a22);
  a06=(a20*a29);
  a06=(a41-a06);
  a18=(a26*a06);
  a27=arg[4]? arg[4][5] : 0;
  a27=(a27-a15);
  a16=arg[4]? arg[4][4] : 0;
  a16=(a16-a17);
  a38=(a27/a16);
  a37=(2.*a38);
  a30=arg[4]? arg[4][6] : 0;
  a30=(a30-a36);
  a45=(a30/a16);
  a46=(a38/a16);
  a47=(a46*a27);
  a47=(a45-a47);
  a48=(a37*a47);
  a18=(a18+a48);
  a23=casadi_sq(a23);
  a38=casadi_sq(a38);
  a23=(a23+a38);
  a38=arg[10]? arg[10][1] : 0;
  a23=(a23+a38);
  a23=sqrt(a23);
  a38=(2.*a23);
  a18=(a18/a38);
  a48=(a40-a15);
  a49=(a18*a48);
  a04=(a04-a17);
  a17=(2.*a06);
  a17=(a06*a17);
  a50=arg[3]? arg[3][7] : 0;
  a50=(a09-a50);
  a50=(a50/a22);
  a41=(a41/a22);
  a41=(a41*a29);
  a50=(a50-a41);
  a06=(a06/a22);
  a41=(a20/a22);
  a41=(a41*a29);
  a06=(a06-a41);
  a06=(a29*a06);
  a20=(a20*a28);
  a06=(a06+a20);
  a50=(a50-a06);
  a26=(a26*a50);
  a17=(a17+a26);
  a26=(2.*a47);
  a26=(a47*a26);
  a50=arg[4]? arg[4][7] : 0;
  a50=(a50-a09);
  a50=(a50/a16);
  a45=(a45/a16);
  a45=(a45*a27);
  a50=(a50-a45);
  a47=(a47/a16);
  a45=(a46/a16);
  a45=(a45*a27);
  a47=(a47-a45);
  a47=(a27*a47);
  a46=(a46*a30);
  a47=(a47+a46);
  a50=(a50-a47);
  a37=(a37*a50);
  a26=(a26+a37);
  a17=(a17+a26);
  a17=(a17/a38);
  a38=(a18/a38);
  a26=(2.*a18);
  a38=(a38*a26);
  a17=(a17-a38);
  a17=(a04*a17);
  a49=(a49+a17);
  a17=(a48*a18);
  a38=arg[5]? arg[5][1] : 0;
  a38=(a38+a23);
  a23=(a39-a36);
  a23=(a38*a23);
  a17=(a17+a23);
  a49=(a49+a17);
  a09=(a09-a49);
  a34=(a12*a34);
  a33=(a33*a08);
  a34=(a34-a33);
  a05=(a03*a05);
  a42=(a42*a19);
  a05=(a05-a42);
  a34=(a34+a05);
  a09=(a09+a34);
  a34=(a25<a04);
  a05=casadi_sq(a16);
  a42=casadi_sq(a04);
  a05=(a05-a42);
  a19=(1./a05);
  a05=(a19/a05);
  a16=(2.*a16);
  a16=(a16*a27);
  a27=(2.*a04);
  a27=(a27*a48);
  a16=(a16-a27);
  a05=(a05*a16);
  a05=(-a05);
  a05=(a34?a05:0);
  a16=(!a34);
  a33=casadi_sq(a22);
  a33=(a33-a42);
  a42=(1./a33);
  a33=(a42/a33);
  a22=(2.*a22);
  a22=(a22*a29);
  a22=(a22-a27);
  a33=(a33*a22);
  a33=(-a33);
  a33=(a16?a33:0);
  a05=(a05+a33);
  a05=(a04*a05);
  a34=(a34?a19:0);
  a16=(a16?a42:0);
  a34=(a34+a16);
  a16=(a34*a48);
  a05=(a05+a16);
  a09=(a09-a05);
  a05=arg[5]? arg[5][3] : 0;
  a18=(a04*a18);
  a48=(a38*a48);
  a18=(a18+a48);
  a36=(a36-a18);
  a39=(a39-a36);
  a39=(a05*a39);
  a09=(a09-a39);
  a39=(a07*a09);
  a36=(a36+a44);
  a34=(a34*a04);
  a36=(a36-a34);
  a38=(a38*a04);
  a15=(a15-a38);
  a40=(a40-a15);
  a05=(a05*a40);
  a36=(a36-a05);
  a08=(a08/a11);
  a05=(a07/a11);
  a05=(a05*a32);
  a08=(a08+a05);
  a05=(a36*a08);
  a39=(a39-a05);
  a24=(a24+a39);
  a01=(a01+a24);
  a24=(a10*a35);
  a39=(a12*a40);
  a24=(a24-a39);
  a01=(a01-a24);
  a24=arg[5]? arg[5][4] : 0;
  a13=(a13*a21);
  a39=(a07*a36);
  a13=(a13+a39);
  a13=(a02-a13);
  a24=(a24*a13);
  a01=(a01-a24);
  a24=(a25<a02);
  a13=1.;
  a39=arg[9]? arg[9][0] : 0;
  a39=(a02/a39);
  a39=casadi_sq(a39);
  a39=(a13-a39);
  a39=(a24?a39:0);
  a24=(!a24);
  a05=arg[8]? arg[8][0] : 0;
  a02=(a02/a05);
  a02=casadi_sq(a02);
  a02=(a13-a02);
  a24=(a24?a02:0);
  a39=(a39+a24);
  a00=(a00*a39);
  a01=(a01/a00);
  if (res[0]!=0) res[0][0]=a01;
  a01=arg[6]? arg[6][1] : 0;
  a00=arg[7]? arg[7][1] : 0;
  a00=(a01*a00);
  a00=(a00*a43);
  a14=(a07*a14);
  a08=(a21*a08);
  a14=(a14-a08);
  a10=(a10/a11);
  a09=(a10*a09);
  a31=(a31/a11);
  a11=(a10/a11);
  a11=(a11*a32);
  a31=(a31+a11);
  a31=(a36*a31);
  a09=(a09-a31);
  a14=(a14+a09);
  a00=(a00+a14);
  a03=(a03*a40);
  a12=(a12*a35);
  a03=(a03-a12);
  a00=(a00-a03);
  a03=arg[5]? arg[5][5] : 0;
  a07=(a07*a21);
  a10=(a10*a36);
  a07=(a07+a10);
  a07=(a43-a07);
  a03=(a03*a07);
  a00=(a00-a03);
  a25=(a25<a43);
  a03=arg[9]? arg[9][1] : 0;
  a03=(a43/a03);
  a03=casadi_sq(a03);
  a03=(a13-a03);
  a03=(a25?a03:0);
  a25=(!a25);
  a07=arg[8]? arg[8][1] : 0;
  a43=(a43/a07);
  a43=casadi_sq(a43);
  a13=(a13-a43);
  a25=(a25?a13:0);
  a03=(a03+a25);
  a01=(a01*a03);
  a00=(a00/a01);
  if (res[0]!=0) res[0][1]=a00;
  return 0;
}

CASADI_SYMBOL_EXPORT int arm2_constrained_uc(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem){
  return casadi_f1(arg, res, iw, w, mem);
}

CASADI_SYMBOL_EXPORT int arm2_constrained_uc_checkout(void) {
  return 0;
}

CASADI_SYMBOL_EXPORT void arm2_constrained_uc_release(int mem) {
}

CASADI_SYMBOL_EXPORT void arm2_constrained_uc_incref(void) {
}

CASADI_SYMBOL_EXPORT void arm2_constrained_uc_decref(void) {
}

CASADI_SYMBOL_EXPORT casadi_int arm2_constrained_uc_n_in(void) { return 11;}

CASADI_SYMBOL_EXPORT casadi_int arm2_constrained_uc_n_out(void) { return 1;}

CASADI_SYMBOL_EXPORT casadi_real arm2_constrained_uc_default_in(casadi_int i) {
  switch (i) {
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* arm2_constrained_uc_name_in(casadi_int i) {
  switch (i) {
    case 0: return "i0";
    case 1: return "i1";
    case 2: return "i2";
    case 3: return "i3";
    case 4: return "i4";
    case 5: return "i5";
    case 6: return "i6";
    case 7: return "i7";
    case 8: return "i8";
    case 9: return "i9";
    case 10: return "i10";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const char* arm2_constrained_uc_name_out(casadi_int i) {
  switch (i) {
    case 0: return "o0";
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* arm2_constrained_uc_sparsity_in(casadi_int i) {
  switch (i) {
    case 0: return casadi_s0;
    case 1: return casadi_s1;
    case 2: return casadi_s2;
    case 3: return casadi_s2;
    case 4: return casadi_s2;
    case 5: return casadi_s3;
    case 6: return casadi_s1;
    case 7: return casadi_s1;
    case 8: return casadi_s1;
    case 9: return casadi_s1;
    case 10: return casadi_s1;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT const casadi_int* arm2_constrained_uc_sparsity_out(casadi_int i) {
  switch (i) {
    case 0: return casadi_s1;
    default: return 0;
  }
}

CASADI_SYMBOL_EXPORT int arm2_constrained_uc_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 11;
  if (sz_res) *sz_res = 1;
  if (sz_iw) *sz_iw = 0;
  if (sz_w) *sz_w = 0;
  return 0;
}

CASADI_SYMBOL_EXPORT int arm2_constrained_uc_work_bytes(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {
  if (sz_arg) *sz_arg = 11*sizeof(const casadi_real*);
  if (sz_res) *sz_res = 1*sizeof(casadi_real*);
  if (sz_iw) *sz_iw = 0*sizeof(casadi_int);
  if (sz_w) *sz_w = 0*sizeof(casadi_real);
  return 0;
}


