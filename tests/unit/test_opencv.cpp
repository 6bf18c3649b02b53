// OpenCV cross-check of the float kernels (docs/golden.md, "OpenCV").
//
// OpenCV is used in this test only. Each check runs one of the library's
// kernels and OpenCV's implementation of the same operation on the same data:
//   fft        dhpsf_fft2_forward / _inverse / _inverse_sym_partial vs cv::dft / cv::idft
//              (layout: spec[c*m + k] = F(row k, column c), the transposed half spectrum)
//   hann       dhpsf_hann_f32 vs cv::createHanningWindow. OpenCV's 2-D window is
//              sqrt(w(i)·w(j)) of the same 1-D formula ½[1 − cos(2πi/(N−1))]; the
//              library (docs/algorithm.md §2.1) uses the product w(i)·w(j), i.e. its square
//   smooth     the cepstrum region the estimator smoothed (ctx->s.cep after
//              dhpsf_estimate_tile) vs an OpenCV power cepstrum (dft → log(|F|²+ε) →
//              idft), annulus mask and cv::GaussianBlur (the smoothing itself is static
//              in cepstrum_f32.c)
//   pipeline   a small OpenCV implementation of the whole tile estimator (window → dft →
//              log power → idft → annulus → GaussianBlur → peak → 3×3 Gaussian fit →
//              θ, p, confidence) as an independent reference for the golden float
//              vectors (tests/golden/*.bin: tiles, and every inner tile of the frames)
//   median     the depth grid's median filter (3, 5) vs cv::medianBlur on the raw
//              per-tile z of a frame with outlier patches. The library's median skips
//              invalid tiles and shrinks at the grid border, cv::medianBlur replicates
//              the border: compared on interior inner tiles of an all-valid grid
// Prints one line per check and ends with "N passed, N failed"; exit status 1
// on any failure, 77 (skipped) in the fixed build.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

extern "C" {
#include "dhpsf/dhpsf.h"
#include "internal.h"
}
#include "golden_fmt.h"

#if DHPSF_FIXED
int main()
{
    std::printf("opencv_check: skipped: fixed build (the OpenCV checks are of the float kernels)\n");
    return 77;
}
#else

namespace {

int n_pass = 0, n_fail = 0;

void report(bool ok, const char *name, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    std::printf("%s %-28s %s\n", ok ? "PASS" : "FAIL", name, msg);
    (ok ? n_pass : n_fail)++;
}

// Bounds. Float FFTs of these sizes agree to ~1e-7 relative; the cepstrum is a
// log domain result of two different FFT implementations, so it gets more room.
const double FFT_SNR_DB = 110.0, FFT_MAX_REL = 1e-5;
const double CEP_SNR_DB = 80.0, CEP_MAX_REL = 1e-4;
const double HANN_TOL = 1e-6;
const double THETA_TOL = 0.05, P_TOL = 0.01, CONF_RTOL = 1e-3;

struct Err {
    double sig = 0, err = 0, maxabs = 0, maxref = 0;
    void add(double ref, double got)
    {
        sig += ref * ref;
        err += (got - ref) * (got - ref);
        maxabs = std::max(maxabs, std::fabs(got - ref));
        maxref = std::max(maxref, std::fabs(ref));
    }
    double snr() const { return err > 0 ? 10.0 * std::log10(sig / err) : INFINITY; }
    double rel() const { return maxref > 0 ? maxabs / maxref : maxabs; }
};

double angle_diff(double a, double b)
{
    double d = std::fmod(std::fabs(a - b), 180.0);
    return d > 90.0 ? 180.0 - d : d;
}

void *aligned(size_t bytes)
{
    void *p = nullptr;
    if (posix_memalign(&p, 64, bytes ? bytes : 1) != 0) std::abort();
    std::memset(p, 0, bytes);
    return p;
}

// ------------------------------------------------------------------ FFT
void check_fft(int m, int n, uint64_t seed)
{
    dhpsf_fft2 f;
    const int nh = n / 2 + 1;
    size_t pb = dhpsf_fft2_plan_bytes(m, n);
    void *plan = aligned(pb);
    char name[64];
    std::snprintf(name, sizeof name, "fft %dx%d", m, n);
    if (dhpsf_fft2_init(&f, m, n, plan, pb) != 0) {
        report(false, name, "dhpsf_fft2_init refused");
        std::free(plan);
        return;
    }
    cv::Mat img(m, n, CV_32F);
    cv::RNG rng(seed);
    rng.fill(img, cv::RNG::UNIFORM, 0.0, 255.0);
    std::vector<float> tile((size_t)m * n), back((size_t)m * n);
    for (int r = 0; r < m; r++)
        for (int c = 0; c < n; c++) tile[(size_t)r * n + c] = img.at<float>(r, c);
    std::vector<dhpsf_cpx> rowspec((size_t)m * nh), spec((size_t)nh * m);
    dhpsf_fft2_forward(&f, tile.data(), rowspec.data(), spec.data());

    cv::Mat F;
    cv::dft(img, F, cv::DFT_COMPLEX_OUTPUT);
    Err e;
    for (int c = 0; c < nh; c++)
        for (int k = 0; k < m; k++) {
            cv::Vec2f z = F.at<cv::Vec2f>(k, c);
            const dhpsf_cpx &s = spec[(size_t)c * m + k];
            e.add(z[0], s.r);
            e.add(z[1], s.i);
        }
    report(e.snr() >= FFT_SNR_DB && e.rel() <= FFT_MAX_REL, name,
           "forward vs cv::dft: SNR %.1f dB, max error %.2e of peak (bounds %.0f dB, %.0e)", e.snr(), e.rel(),
           FFT_SNR_DB, FFT_MAX_REL);

    // inverse: both unnormalised (× m·n)
    dhpsf_fft2_inverse(&f, spec.data(), rowspec.data(), back.data());
    cv::Mat inv;
    cv::idft(F, inv, cv::DFT_REAL_OUTPUT);
    Err ei;
    for (int r = 0; r < m; r++)
        for (int c = 0; c < n; c++) ei.add(inv.at<float>(r, c), back[(size_t)r * n + c]);
    std::snprintf(name, sizeof name, "ifft %dx%d", m, n);
    report(ei.snr() >= FFT_SNR_DB && ei.rel() <= FFT_MAX_REL, name,
           "inverse vs cv::idft: SNR %.1f dB, max error %.2e of peak", ei.snr(), ei.rel());

    // the partial inverse of a real symmetric spectrum (the cepstrum's)
    const int R = std::min(20, std::min(m, n) / 2 - 1), w = 2 * R + 1;
    std::vector<float> L((size_t)nh * m), out((size_t)w * w), rowout(n);
    std::vector<dhpsf_cpx> colbuf(2 * (size_t)m), rows((size_t)w * nh);
    cv::Mat Lfull(m, n, CV_32FC2);
    for (int k = 0; k < m; k++)
        for (int c = 0; c < n; c++) {
            cv::Vec2f z = F.at<cv::Vec2f>(k, c);
            float v = std::log(z[0] * z[0] + z[1] * z[1] + 1e-3f);
            Lfull.at<cv::Vec2f>(k, c) = cv::Vec2f(v, 0.0f);
            if (c < nh) L[(size_t)c * m + k] = v;
        }
    dhpsf_fft2_inverse_sym_partial(&f, L.data(), R, colbuf.data(), rows.data(), rowout.data(), out.data());
    cv::Mat C;
    cv::idft(Lfull, C, cv::DFT_COMPLEX_OUTPUT);
    Err ep;
    for (int v = -R; v <= R; v++)
        for (int u = -R; u <= R; u++)
            ep.add(C.at<cv::Vec2f>((v + m) % m, (u + n) % n)[0], out[(size_t)(v + R) * w + (u + R)]);
    std::snprintf(name, sizeof name, "ifft-sym-partial %dx%d", m, n);
    report(ep.snr() >= FFT_SNR_DB - 20 && ep.rel() <= FFT_MAX_REL * 10, name,
           "lags ±%d vs cv::idft of log power: SNR %.1f dB, max error %.2e of peak", R, ep.snr(), ep.rel());
    std::free(plan);
}

// ------------------------------------------------------------------ Hann
void check_hann(int N)
{
    std::vector<float> w(N);
    dhpsf_hann_f32(w.data(), N);
    cv::Mat cvw;
    cv::createHanningWindow(cvw, cv::Size(N, N), CV_64F);
    double diag = 0, prod = 0;
    for (int i = 0; i < N; i++) {
        diag = std::max(diag, std::fabs(w[i] - cvw.at<double>(i, i)));
        for (int j = 0; j < N; j++) {
            double c = cvw.at<double>(i, j);
            prod = std::max(prod, std::fabs((double)w[i] * w[j] - c * c));
        }
    }
    char name[64];
    std::snprintf(name, sizeof name, "hann %d", N);
    report(diag <= HANN_TOL && prod <= HANN_TOL, name,
           "1-D = diagonal of cv::createHanningWindow: %.1e; 2-D w(i)w(j) = its square: %.1e", diag, prod);
}

// --------------------------------------------------- the OpenCV estimator
struct CtxBox {
    void *mem = nullptr;
    dhpsf_ctx *ctx = nullptr;
    ~CtxBox() { std::free(mem); }
};

bool make_ctx(CtxBox &b, const dhpsf_config &cfg, const dhpsf_calib *cal)
{
    size_t need = dhpsf_workspace_size(&cfg, cal);
    if (!need) return false;
    b.mem = aligned(need);
    return dhpsf_init(b.mem, need, &cfg, cal, &b.ctx) == DHPSF_OK;
}

struct Est {
    double theta = NAN, p = NAN, conf = 0;
    bool has_peak = false;
    bool tie = false;   // another searched lag within 1e-5 of the peak: either may win in float
    cv::Mat cep;   // smoothed, masked cepstrum, fftshifted (lag 0 at (m/2, n/2))
};

double median_of(std::vector<float> v)
{
    size_t n = v.size(), h = n / 2;
    std::nth_element(v.begin(), v.begin() + h, v.end());
    double a = v[h];
    if (n & 1) return a;
    double b = *std::max_element(v.begin(), v.begin() + h);
    return 0.5 * (a + b);
}

// The estimator of docs/algorithm.md §2 with the library's conventions, in OpenCV.
// cal != nullptr: the frame processing's search — the peak only on the
// calibrated locus (lags within 1 + s of 2·p(θ)), confidence = its margin over
// the strongest rival — another place on the locus beyond 2s + 2 lags (a second
// depth; lags off the locus are no rival, issue #18) — in robust spread units; nullptr: dhpsf_estimate_tile's, anywhere in the annulus,
// confidence = height over the median.
Est opencv_estimate(const cv::Mat &tile, const dhpsf_config &rc, const dhpsf_calib *cal = nullptr)
{
    const int m = tile.rows, n = tile.cols;
    Est out;
    // window: the library's w(i)w(j) is the square of OpenCV's sqrt(w(i)w(j))
    cv::Mat hw, win, t;
    cv::createHanningWindow(hw, cv::Size(n, m), CV_64F);
    win = hw.mul(hw);
    tile.convertTo(t, CV_64F);
    t = t.mul(win);
    double mu = cv::sum(t)[0] / cv::sum(win)[0];   // window-weighted mean, removed
    t = t - mu * win;
    cv::Mat t32, F, planes[2], P, Lg, C;
    t.convertTo(t32, CV_32F);
    cv::dft(t32, F, cv::DFT_COMPLEX_OUTPUT);
    cv::split(F, planes);
    P = planes[0].mul(planes[0]) + planes[1].mul(planes[1]);
    double pmax;
    cv::minMaxLoc(P, nullptr, &pmax);
    cv::log(P + (1e-6 * pmax + 1e-30), Lg);
    cv::Mat Lc[2] = {Lg, cv::Mat::zeros(m, n, CV_32F)}, L2;
    cv::merge(Lc, 2, L2);
    cv::idft(L2, C, cv::DFT_COMPLEX_OUTPUT);
    cv::Mat cep(m, n, CV_32F);
    const float lo = 2.0f * rc.annulus_lo_px, hi = 2.0f * rc.annulus_hi_px, lo2 = lo * lo, hi2 = hi * hi;
    for (int y = 0; y < m; y++)
        for (int x = 0; x < n; x++) {
            int v = y - m / 2, u = x - n / 2;
            float rr = (float)(u * u + v * v);
            cep.at<float>(y, x) = (rr < lo2 || rr > hi2) ? 0.0f : C.at<cv::Vec2f>((v + m) % m, (u + n) % n)[0];
        }
    const int ks = (int)std::ceil(3.0f * rc.smooth_px);
    cv::GaussianBlur(cep, out.cep, cv::Size(2 * ks + 1, 2 * ks + 1), rc.smooth_px, rc.smooth_px,
                     cv::BORDER_CONSTANT);
    // peak in one half-plane of the annulus (v > 0, or v = 0 and u > 0), scan order as the library
    std::vector<float> sel;
    float best = -INFINITY;
    int bu = 0, bv = 0;
    const int r = (int)std::ceil(hi) + ks + 1;
    const float tol = 1.0f + rc.smooth_px, guard = tol + 2.0f * rc.smooth_px, g = 2.0f * rc.smooth_px + 2.0f;
    // 0 none, 1 off the locus, 2 its flanks, 3 on it
    auto lag_class = [&](int u, int v) {
        float rr = (float)(u * u + v * v);
        if (rr < lo2 || rr > hi2 || (v == 0 && u <= 0)) return 0;
        if (!cal) return 3;
        float th = std::atan2((float)v, (float)u) * 57.29577951f, pc;
        if (th >= 180.0f) th -= 180.0f;
        float z = dhpsf_calib_z(cal, th, &pc);
        if (!(z == z)) return 1;
        float d = std::fabs(std::sqrt(rr) - 2.0f * pc);
        return d <= tol ? 3 : (d <= guard ? 2 : 1);
    };
    for (int v = 0; v <= r; v++)
        for (int u = -r; u <= r; u++) {
            int k = lag_class(u, v);
            if (k == 0) continue;
            float val = out.cep.at<float>(v + m / 2, u + n / 2);
            sel.push_back(val);
            if (k == 3 && val > best) { best = val; bu = u; bv = v; }
        }
    if (sel.size() < 8 || best == -INFINITY) return out;
    for (int v = 0; v <= r; v++)
        for (int u = -r; u <= r; u++)
            if (lag_class(u, v) == 3 && (u != bu || v != bv) &&
                out.cep.at<float>(v + m / 2, u + n / 2) > best - 1e-5f * std::fabs(best))
                out.tie = true;
    double med = median_of(sel);
    std::vector<float> dev(sel.size());
    for (size_t i = 0; i < sel.size(); i++) dev[i] = (float)std::fabs(sel[i] - med);
    double spread = 1.4826 * median_of(dev);
    if (!(best > med) || !(spread > 0)) return out;
    double rival = med;
    if (cal) {
        const int g2 = (int)(g * g);
        for (int v = 0; v <= r; v++)
            for (int u = -r; u <= r; u++) {
                if (lag_class(u, v) != 3) continue;
                float val = out.cep.at<float>(v + m / 2, u + n / 2);
                if (!(val > rival)) continue;
                int d1 = (u - bu) * (u - bu) + (v - bv) * (v - bv), d2 = (u + bu) * (u + bu) + (v + bv) * (v + bv);
                if (d1 <= g2 || d2 <= g2) continue;
                rival = val;
            }
    }
    out.conf = (best - rival) / spread;
    // Gaussian (log-parabola) fit through the peak and its 4-neighbours, per axis
    auto at = [&](int u, int v) { return (double)out.cep.at<float>(v + m / 2, u + n / 2) - med; };
    double su = bu, sv = bv, f0 = at(bu, bv);
    double fl = at(bu - 1, bv), fr = at(bu + 1, bv), fu = at(bu, bv - 1), fd = at(bu, bv + 1);
    // only through a true local maximum, as the library (the locus peak need not be one)
    if (f0 > 0 && fl > 0 && fr > 0 && f0 >= fl && f0 >= fr) {
        double a = std::log(fl), b = std::log(f0), c = std::log(fr), den = a - 2 * b + c;
        if (den < 0) su += 0.5 * (a - c) / den;
    }
    if (f0 > 0 && fu > 0 && fd > 0 && f0 >= fu && f0 >= fd) {
        double a = std::log(fu), b = std::log(f0), c = std::log(fd), den = a - 2 * b + c;
        if (den < 0) sv += 0.5 * (a - c) / den;
    }
    double th = std::atan2(sv, su) * 180.0 / M_PI;
    if (th < 0) th += 180.0;
    if (th >= 180.0) th -= 180.0;
    out.theta = th;
    out.p = 0.5 * std::sqrt(su * su + sv * sv);
    out.has_peak = true;
    return out;
}

// --------------------------------------------------------- golden vectors
std::string golden_dir;

struct Vec {
    gf_file g{};
    dhpsf_calib_buf cal{};
    dhpsf_config cfg{};
    int height = 0, type = 0;
    bool ok = false;
};

bool load_vec(const char *name, Vec &v)
{
    std::string path = golden_dir + "/" + name + ".bin";
    if (gf_load(path.c_str(), &v.g) != 0) {
        report(false, name, "golden vector %s missing or malformed", path.c_str());
        return false;
    }
    char *text = gf_text(&v.g, "calib");
    int line = 0;
    int32_t ci[11];
    float cf[6];
    if (!text || dhpsf_calib_parse(text, std::strlen(text), &v.cal, &line) != DHPSF_OK ||
        gf_get(&v.g, "config", GF_I32, ci, 11) != 0 || gf_get(&v.g, "config_f", GF_F32, cf, 6) != 0) {
        std::free(text);
        report(false, name, "golden vector %s: calibration or config unreadable", path.c_str());
        return false;
    }
    std::free(text);
    v.cfg.width = ci[0]; v.height = ci[1]; v.cfg.planes = ci[2]; v.cfg.depth_only = ci[3];
    v.cfg.tile_w = ci[4]; v.cfg.tile_h = ci[5]; v.cfg.q = ci[6]; v.cfg.median = ci[7]; v.cfg.peak = ci[8];
    v.type = ci[9];
    v.cfg.annulus_lo_px = cf[0]; v.cfg.annulus_hi_px = cf[1]; v.cfg.smooth_px = cf[2];
    v.cfg.wiener_sigma = cf[3]; v.cfg.wiener_snr = cf[4]; v.cfg.conf_min = cf[5];
    v.ok = true;
    return true;
}

std::vector<float> sec_f32(const gf_file &g, const char *name)
{
    long n = gf_count(&g, name, GF_F32);
    std::vector<float> out(n > 0 ? (size_t)n : 0);
    if (n > 0) gf_get(&g, name, GF_F32, out.data(), (size_t)n);
    return out;
}

struct Agree {
    int n = 0, compared = 0, peak_mismatch = 0, ties = 0;
    double th = 0, p = 0, conf = 0;
    void add(const Est &e, double th_ref, double p_ref, double conf_ref)
    {
        n++;
        bool ref_peak = th_ref == th_ref;
        if (ref_peak != e.has_peak) { peak_mismatch++; return; }
        if (!ref_peak) return;
        if (e.tie) { ties++; return; }
        compared++;
        th = std::max(th, angle_diff(e.theta, th_ref));
        p = std::max(p, std::fabs(e.p - p_ref));
        conf = std::max(conf, std::fabs(e.conf - conf_ref) / std::max(1.0, std::fabs(conf_ref)));
    }
    bool ok() const { return !peak_mismatch && th <= THETA_TOL && p <= P_TOL && conf <= CONF_RTOL; }
};

void report_agree(const char *name, const char *what, const Agree &a)
{
    report(a.ok() && a.ties * 10 <= a.n, name, "%s: %d tiles, %d with a peak compared (%d ties skipped), peak found "
           "differently %d; worst dθ %.2e°, dp %.2e px, conf rel %.2e", what, a.n, a.compared, a.ties,
           a.peak_mismatch, a.th, a.p, a.conf);
}

// The golden tile vectors: OpenCV estimator vs the committed outputs, vs
// dhpsf_estimate_tile now, and the smoothing vs cv::GaussianBlur.
void check_tile_vector(const char *name)
{
    Vec v;
    if (!load_vec(name, v)) return;
    dhpsf_config rc = v.cfg;
    if (dhpsf_config_resolve(&rc, &v.cal.cal) != DHPSF_OK || rc.peak != DHPSF_PEAK_FIT) {
        report(false, name, "configuration does not resolve (or not the FIT peak)");
        gf_free(&v.g);
        return;
    }
    CtxBox box;
    if (!make_ctx(box, v.cfg, &v.cal.cal)) {
        report(false, name, "dhpsf_init failed");
        gf_free(&v.g);
        return;
    }
    const int m = rc.tile_h, n = rc.tile_w;
    std::vector<float> th = sec_f32(v.g, "tile_theta"), p = sec_f32(v.g, "tile_p"), conf = sec_f32(v.g, "tile_conf");
    const long k = (long)th.size();
    std::vector<unsigned char> in((size_t)k * m * n);
    if (k == 0 || gf_get(&v.g, "input", GF_U8, in.data(), in.size()) != 0) {
        report(false, name, "tile inputs unreadable");
        gf_free(&v.g);
        return;
    }
    Agree golden, now;
    Err smooth;
    const dhpsf_ctx *ctx = box.ctx;
    const int r = ctx->r, w = 2 * r + 1;
    for (long i = 0; i < k; i++) {
        cv::Mat tile(m, n, CV_32F);
        for (int y = 0; y < m; y++)
            for (int x = 0; x < n; x++) tile.at<float>(y, x) = in[((size_t)i * m + y) * n + x];
        Est e = opencv_estimate(tile, rc);
        golden.add(e, th[i], p[i], conf[i]);
        dhpsf_tile t;
        if (dhpsf_estimate_tile(box.ctx, (const float *)tile.ptr<float>(0), (size_t)n, &t) != DHPSF_OK) {
            report(false, name, "dhpsf_estimate_tile failed");
            break;
        }
        now.add(e, t.theta_deg, t.p_px, t.conf);
        // the library's smoothed region (lags -r..r) vs GaussianBlur of OpenCV's cepstrum
        for (int vv = -r; vv <= r; vv++)
            for (int u = -r; u <= r; u++)
                smooth.add(e.cep.at<float>(vv + m / 2, u + n / 2), ctx->s.cep[(size_t)(vv + r) * w + (u + r)]);
    }
    char what[96];
    std::snprintf(what, sizeof what, "%s smoothing", name);
    report(smooth.snr() >= CEP_SNR_DB && smooth.rel() <= CEP_MAX_REL, what,
           "estimator's smoothed cepstrum vs cv::GaussianBlur (s %.3g px, kernel %d, zero border) of an "
           "OpenCV power cepstrum: SNR %.1f dB, max error %.2e of peak",
           (double)rc.smooth_px, 2 * ctx->ks + 1, smooth.snr(), smooth.rel());
    std::snprintf(what, sizeof what, "%s vs golden", name);
    report_agree(what, "OpenCV estimator vs committed float outputs", golden);
    std::snprintf(what, sizeof what, "%s vs library", name);
    report_agree(what, "OpenCV estimator vs dhpsf_estimate_tile", now);
    gf_free(&v.g);
}

// The golden frames: every depth tile's raw θ, p, confidence vs the OpenCV
// estimator on the same window of the depth plane.
void check_frame_vector(const char *name)
{
    Vec v;
    if (!load_vec(name, v)) return;
    dhpsf_config rc = v.cfg;
    int32_t grid[2];
    if (dhpsf_config_resolve(&rc, &v.cal.cal) != DHPSF_OK || gf_get(&v.g, "grid", GF_I32, grid, 2) != 0) {
        report(false, name, "configuration or grid unreadable");
        gf_free(&v.g);
        return;
    }
    const int W = rc.width, H = v.height, planes = rc.planes, m = rc.tile_h, n = rc.tile_w;
    const int sx = n / rc.q, sy = m / rc.q, dp = planes == 3 ? 1 : 0;
    const size_t ns = (size_t)W * H * planes;
    std::vector<float> img(ns);
    if (v.type == DHPSF_SAMPLE_U16) {
        std::vector<uint16_t> in(ns);
        gf_get(&v.g, "input", GF_U16, in.data(), ns);
        for (size_t i = 0; i < ns; i++) img[i] = in[i];
    } else {
        std::vector<unsigned char> in(ns);
        gf_get(&v.g, "input", GF_U8, in.data(), ns);
        for (size_t i = 0; i < ns; i++) img[i] = in[i];
    }
    std::vector<float> th = sec_f32(v.g, "tile_theta"), p = sec_f32(v.g, "tile_p"), conf = sec_f32(v.g, "tile_conf");
    Agree a;
    // grid tile (0, 0) is a border tile: ey rows and ex columns precede the inner tiles
    const int ey = (m / 4 + sy - 1) / sy, ex = (n / 4 + sx - 1) / sx;
    for (int kr = 0; kr < grid[1]; kr++)
        for (int kc = 0; kc < grid[0]; kc++) {
            const int y0 = (kr - ey) * sy, x0 = (kc - ex) * sx;
            if (y0 < 0 || x0 < 0 || y0 + m > H || x0 + n > W) continue;  // border tiles: the library's own fill
            cv::Mat tile(m, n, CV_32F);
            for (int y = 0; y < m; y++)
                for (int x = 0; x < n; x++)
                    tile.at<float>(y, x) = img[((size_t)(y0 + y) * W + (x0 + x)) * planes + dp];
            size_t i = (size_t)kr * grid[0] + kc;
            a.add(opencv_estimate(tile, rc, &v.cal.cal), th[i], p[i], conf[i]);
        }
    char what[96];
    std::snprintf(what, sizeof what, "%s vs golden", name);
    report_agree(what, "OpenCV estimator vs committed raw tile estimates", a);
    gf_free(&v.g);
}

// ------------------------------------------------------------ median
// A frame with outlier patches, rendered with OpenCV: white-noise texture,
// each depth layer convolved (cv::filter2D) with its two-lobe kernel.
void render_pair(const cv::Mat &src, cv::Mat &dst, double theta_deg, double p, double sigma)
{
    const double th = theta_deg * M_PI / 180.0, dx = p * std::cos(th), dy = p * std::sin(th);
    const int R = (int)std::ceil(p + 4 * sigma);
    cv::Mat k(2 * R + 1, 2 * R + 1, CV_32F);
    double sum = 0;
    for (int y = -R; y <= R; y++)
        for (int x = -R; x <= R; x++) {
            double a = std::exp(-((x - dx) * (x - dx) + (y - dy) * (y - dy)) / (2 * sigma * sigma));
            double b = std::exp(-((x + dx) * (x + dx) + (y + dy) * (y + dy)) / (2 * sigma * sigma));
            k.at<float>(y + R, x + R) = (float)(a + b);
            sum += a + b;
        }
    k /= sum;
    cv::Mat out;
    // filter2D correlates; the kernel is point-symmetric, so this is the convolution
    cv::filter2D(src, out, CV_32F, k, cv::Point(-1, -1), 0, cv::BORDER_REFLECT_101);
    dst += out;
}

void check_median()
{
    const int W = 256, H = 256;
    static float z[21], th[21], pp[21];
    dhpsf_calib cal{};
    for (int i = 0; i < 21; i++) {
        z[i] = 950.0f + 5.0f * i;
        th[i] = 5.0f + 8.5f * i;
        pp[i] = 5.5f + 0.1f * i;
    }
    cal.n = 21; cal.z_mm = z; cal.theta_deg = th; cal.p_px = pp; cal.sigma_px = 1.3f;
    cal.theta_min_deg = th[0]; cal.theta_max_deg = th[20]; cal.p_min_px = pp[0]; cal.p_max_px = pp[20];
    auto theta_of = [](double zz) { return 5.0 + 170.0 * (zz - 950.0) / 100.0; };
    auto p_of = [](double zz) { return 5.5 + 2.0 * (zz - 950.0) / 100.0; };

    // depth: three bands of a slanted scene plus outlier patches of one tile step
    cv::Mat depth(H, W, CV_32F);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) depth.at<float>(y, x) = (float)(985.0 + 15.0 * (x / 86));
    const int patches[][2] = {{80, 72}, {152, 136}, {104, 184}};
    for (auto &pc : patches) depth(cv::Rect(pc[0], pc[1], 20, 20)).setTo(1035.0f);
    cv::Mat tex(H, W, CV_32F), img = cv::Mat::zeros(H, W, CV_32F);
    cv::RNG rng(20240607);
    rng.fill(tex, cv::RNG::UNIFORM, 20.0, 230.0);
    std::vector<float> levels = {985.0f, 1000.0f, 1015.0f, 1035.0f};
    for (float lv : levels) {
        cv::Mat mask = (depth == lv), layer = cv::Mat::zeros(H, W, CV_32F);
        tex.copyTo(layer, mask);
        render_pair(layer, img, theta_of(lv), p_of(lv), 1.3);
    }

    // raw z (median off) and the library's median of 3 and 5
    std::vector<dhpsf_tile> tiles[3];
    int cols = 0, rows = 0;
    const int meds[3] = {1, 3, 5};
    for (int mi = 0; mi < 3; mi++) {
        dhpsf_config cfg{};
        cfg.width = W; cfg.tile_w = cfg.tile_h = 64; cfg.q = 4; cfg.depth_only = 1;
        // every tile with a peak: no margin, texture or error-bar test (the
        // σ limit would invalidate the outliers the median is to move)
        cfg.median = meds[mi]; cfg.conf_min = -1.0f; cfg.tex_min = -1.0f; cfg.max_sigma_mm = -1.0f;
        CtxBox box;
        dhpsf_grid g;
        if (!make_ctx(box, cfg, &cal) || dhpsf_grid_for(box.ctx, H, &g) != DHPSF_OK) {
            report(false, "median", "context for median %d failed", meds[mi]);
            return;
        }
        cols = g.cols; rows = g.rows;
        tiles[mi].resize((size_t)cols * rows);
        dhpsf_framebuf fb{};
        fb.width = W; fb.height = H; fb.tiles = tiles[mi].data(); fb.tiles_cols = cols; fb.tiles_rows = rows;
        dhpsf_sink sink;
        dhpsf_framebuf_sink(&fb, &sink);
        dhpsf_band b{};
        b.width = W; b.rows = H; b.planes = 1; b.type = DHPSF_SAMPLE_F32;
        b.plane[0] = img.ptr<float>(0); b.pixel_stride = 1; b.row_stride = img.step[0];
        if (dhpsf_process_frame(box.ctx, &b, &sink) != DHPSF_OK || fb.overflow) {
            report(false, "median", "process_frame (median %d) failed", meds[mi]);
            return;
        }
    }
    cv::Mat rawz(rows, cols, CV_32F);
    int invalid = 0, outliers = 0;
    for (int i = 0; i < rows * cols; i++) {
        rawz.at<float>(i / cols, i % cols) = tiles[0][i].z_mm;
        invalid += !tiles[0][i].valid;
    }
    for (int mi = 1; mi < 3; mi++) {
        const int k = meds[mi], h = k / 2;
        cv::Mat ref;
        cv::medianBlur(rawz, ref, k);
        int compared = 0, differ = 0, changed = 0;
        double maxd = 0;
        // an inner tile's median is over inner tiles only (docs/algorithm.md §2.7):
        // compared where the whole neighbourhood is inner
        const int e = (64 / 4 + 15) / 16, ri1 = e + (H - 64) / 16, ci1 = e + (W - 64) / 16;
        for (int r = e + h; r <= ri1 - h; r++)
            for (int c = e + h; c <= ci1 - h; c++) {
                bool all_valid = true;
                for (int rr = r - h; rr <= r + h; rr++)
                    for (int cc = c - h; cc <= c + h; cc++) all_valid = all_valid && tiles[0][rr * cols + cc].valid;
                if (!all_valid) continue;
                float lib = tiles[mi][r * cols + c].z_mm, cvz = ref.at<float>(r, c);
                compared++;
                if (std::memcmp(&lib, &cvz, sizeof lib) != 0) differ++;
                maxd = std::max(maxd, (double)std::fabs(lib - cvz));
                if (std::fabs(lib - rawz.at<float>(r, c)) > 3.0f) changed++;
            }
        if (mi == 1) outliers = changed;
        char name[32];
        std::snprintf(name, sizeof name, "median %dx%d", k, k);
        report(differ == 0 && compared > 0 && (mi > 1 || changed > 0), name,
               "grid %dx%d (%d invalid): %d interior tiles vs cv::medianBlur(ksize %d): %d differ (max %.3g mm); "
               "%d outlier tile(s) moved > 3 mm",
               cols, rows, invalid, compared, k, differ, maxd, changed);
    }
    (void)outliers;
}

void find_golden_dir(const char *argv0)
{
    const char *env = std::getenv("DHPSF_GOLDEN_DIR");
    if (env && *env) { golden_dir = env; return; }
    auto exists = [](const std::string &d) {
        FILE *f = std::fopen((d + "/tile64.bin").c_str(), "rb");
        if (f) std::fclose(f);
        return f != nullptr;
    };
    golden_dir = "tests/golden";
    if (exists(golden_dir)) return;
    std::string a = argv0 ? argv0 : "";
    size_t s = a.rfind('/');
    if (s != std::string::npos && exists(a.substr(0, s) + "/../../tests/golden"))
        golden_dir = a.substr(0, s) + "/../../tests/golden";
}

}  // namespace

int main(int argc, char **argv)
{
    (void)argc;
    if (dhpsf_arith() != DHPSF_ARITH_FLOAT) {
        std::printf("opencv_check: skipped: the library is the %s build\n", dhpsf_arithmetic());
        return 77;
    }
    find_golden_dir(argv[0]);
    std::printf("opencv_check: OpenCV %s, library %d.%d.%d (%s), golden vectors in %s\n", CV_VERSION,
                DHPSF_VERSION_MAJOR, DHPSF_VERSION_MINOR, DHPSF_VERSION_PATCH, dhpsf_arithmetic(),
                golden_dir.c_str());
    cv::setNumThreads(1);
    check_fft(64, 64, 1);
    check_fft(128, 128, 2);
    check_fft(64, 128, 3);
    check_fft(256, 32, 4);
    check_fft(256, 256, 5);
    for (int n : {32, 64, 128, 256}) check_hann(n);
    check_tile_vector("tile64");
    check_tile_vector("tile128");
    check_frame_vector("frame_grey");
    check_frame_vector("frame_rgb");
    check_median();
    std::printf("\n%d passed, %d failed\n", n_pass, n_fail);
    return n_fail ? 1 : 0;
}
#endif
