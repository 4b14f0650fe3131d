// Algorithm 1 (simulated annealing of every agent's connected set) on the CPU, one chain per row, fused:
// the same moves, incremental costs and Metropolis decisions as swift_pyg.smallworld.anneal's tensor loop,
// driven by the same random draws, with each row's state kept in thread-local buffers.
#include <ATen/ATen.h>  // not torch/extension.h: ATen alone compiles in a fraction of the time
#include <ATen/Parallel.h>
#include <algorithm>
#include <vector>

namespace {

template <typename T>
struct Row {
  // order: members first, then candidates, then the agent and padding (as in the tensor version).
  std::vector<int64_t> order;
  std::vector<T> near1, near2, saving;
  std::vector<int64_t> arg1;
  std::vector<int64_t> src;
};

// Nearest and second-nearest source (members and the agent itself) of every column w, which source is
// nearest (first on ties), and the isolation each source saves.
template <typename T>
void nearest_sources(Row<T>& s, int64_t members, int64_t self, const T* cols, int64_t base, int64_t n, T big) {
  s.src.assign(s.order.begin(), s.order.begin() + members);
  s.src.push_back(self);
  const int64_t k = static_cast<int64_t>(s.src.size());
  std::fill(s.saving.begin(), s.saving.end(), T(0));
  for (int64_t w = 0; w < n; ++w) {
    T d1 = cols[(base + s.src[0]) * n + w];
    int64_t p1 = 0;
    for (int64_t q = 1; q < k; ++q) {
      const T d = cols[(base + s.src[q]) * n + w];
      if (d < d1) { d1 = d; p1 = q; }
    }
    T d2 = big;
    for (int64_t q = 0; q < k; ++q)
      if (q != p1) d2 = std::min(d2, cols[(base + s.src[q]) * n + w]);
    s.near1[w] = d1; s.near2[w] = d2; s.arg1[w] = s.src[p1];
    s.saving[s.src[p1]] += d2 - d1;
  }
}

template <typename T>
void anneal_rows(const T* cols, const T* connection, int64_t* order, T* n_members, T* n_candidates, T* conn,
                 T* iso, T* cost, const T* a, const T* bt, const int64_t* self_index, const int64_t* scene_base,
                 const double* temperatures, const T* u_member, const T* u_candidate, const T* u_accept,
                 const bool* pick_remove, const bool* pick_add, int64_t rows, int64_t n, int64_t iterations, T big) {
  at::parallel_for(0, rows, 1, [&](int64_t begin, int64_t end) {
    Row<T> s;
    s.near1.resize(n); s.near2.resize(n); s.saving.resize(n); s.arg1.resize(n);
    for (int64_t r = begin; r < end; ++r) {
      int64_t* ord = order + r * n;
      s.order.assign(ord, ord + n);
      T nm = n_members[r], nc = n_candidates[r], c = conn[r], is = iso[r], total = cost[r];
      const int64_t base = scene_base[r], self = self_index[r];
      const T* conn_row = connection + r * n;
      nearest_sources(s, static_cast<int64_t>(nm), self, cols, base, n, big);
      for (int64_t it = 0; it < iterations; ++it) {
        const int64_t at = it * rows + r;
        const bool has_member = nm > 0, has_candidate = nc > 0;
        const bool remove = has_member && (pick_remove[at] || !has_candidate);
        const bool add = has_candidate && (pick_add[at] || !has_member);
        if (!(remove || add)) continue;
        const bool swap = remove && add;
        const T um = u_member[at] * nm, uc = u_candidate[at] * nc + nm;
        const int64_t jp = std::min<int64_t>(static_cast<int64_t>(um), n - 1);
        const int64_t kp = std::min<int64_t>(static_cast<int64_t>(uc), n - 1);
        const int64_t j = s.order[jp], k = s.order[kp];
        T iso_new;
        if (remove && !swap) {
          iso_new = is + s.saving[j];
        } else {
          const T* to_k = cols + (base + k) * n;
          iso_new = 0;
          for (int64_t w = 0; w < n; ++w) {
            const T from = swap ? std::max(s.near1[w], s.arg1[w] == j ? s.near2[w] : T(0)) : s.near1[w];
            iso_new += std::min(from, to_k[w]);
          }
        }
        const T conn_new = c - (remove ? conn_row[j] : T(0)) + (add ? conn_row[k] : T(0));
        const T cost_new = a[r] * conn_new + bt[r] * iso_new;
        if (!(cost_new - total < static_cast<T>(temperatures[it]) * u_accept[at])) continue;
        const int64_t members = static_cast<int64_t>(nm);
        const int64_t pos_a = remove ? jp : kp;
        const int64_t pos_b = swap ? kp : (add ? members : members - 1);
        std::swap(s.order[pos_a], s.order[pos_b]);
        const T change = T(add && !remove) - T(remove && !add);
        nm += change; nc -= change;
        c = conn_new; is = iso_new; total = cost_new;
        nearest_sources(s, static_cast<int64_t>(nm), self, cols, base, n, big);
      }
      std::copy(s.order.begin(), s.order.end(), ord);
      n_members[r] = nm; n_candidates[r] = nc; conn[r] = c; iso[r] = is; cost[r] = total;
    }
  });
}

}  // namespace

// In-place on order, n_members, n_candidates, conn, iso and cost (copies made by the caller).
void anneal_cpu(at::Tensor cols, at::Tensor connection, at::Tensor order, at::Tensor n_members,
                at::Tensor n_candidates, at::Tensor conn, at::Tensor iso, at::Tensor cost, at::Tensor a,
                at::Tensor bt, at::Tensor self_index, at::Tensor scene_base, at::Tensor temperatures,
                at::Tensor u_member, at::Tensor u_candidate, at::Tensor u_accept, at::Tensor pick_remove,
                at::Tensor pick_add, double big) {
  const int64_t rows = order.size(0), n = order.size(1), iterations = temperatures.size(0);
  AT_DISPATCH_FLOATING_TYPES(cols.scalar_type(), "anneal_cpu", [&] {
    anneal_rows<scalar_t>(cols.data_ptr<scalar_t>(), connection.data_ptr<scalar_t>(), order.data_ptr<int64_t>(),
                          n_members.data_ptr<scalar_t>(), n_candidates.data_ptr<scalar_t>(), conn.data_ptr<scalar_t>(),
                          iso.data_ptr<scalar_t>(), cost.data_ptr<scalar_t>(), a.data_ptr<scalar_t>(),
                          bt.data_ptr<scalar_t>(), self_index.data_ptr<int64_t>(), scene_base.data_ptr<int64_t>(),
                          temperatures.data_ptr<double>(), u_member.data_ptr<scalar_t>(),
                          u_candidate.data_ptr<scalar_t>(), u_accept.data_ptr<scalar_t>(),
                          pick_remove.data_ptr<bool>(), pick_add.data_ptr<bool>(), rows, n, iterations,
                          static_cast<scalar_t>(big));
  });
}
