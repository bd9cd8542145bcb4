/*
 * Free-running bridge: UART0 behind a pty and a TCP server, the core paced at a multiple of real
 * time. One owner of the link at a time (quademu.h). Everything runs in the caller's thread in
 * slices; only qe_bridge_stop() is thread-safe.
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include "qe_internal.h"

#define QE_MAX_LAG_S 0.1   /* further behind than this, give up catching up: no bursts */
#define QE_POLL_NS 1000000 /* 1 ms slices bound the added UART latency */
#define QE_BACKLOG 4096    /* stop reading the host while this much waits for the AVR */

enum { QE_OWNER_NONE, QE_OWNER_PTY, QE_OWNER_TCP };
static const char *const owner_name[] = {"nobody", "the pty", "the TCP client"};

void qe_bridge_init(qe_t *e) {
  qe_bridge_t *b = &e->bridge;
  b->pty_master = b->pty_slave = b->listen_fd = b->client_fd = -1;
  b->slave_open = 0;
  b->owner = b->dropped_from = QE_OWNER_NONE;
  atomic_init(&b->stop, 0);
}

static void close_fd(int *fd) {
  if (*fd >= 0) close(*fd);
  *fd = -1;
}

static int open_pty(qe_t *e, char *path, size_t len) {
  qe_bridge_t *b = &e->bridge;
  b->pty_master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (b->pty_master < 0 || grantpt(b->pty_master) || unlockpt(b->pty_master) ||
      ptsname_r(b->pty_master, path, len)) {
    qe_set_error(e, "cannot create a pty: %s", strerror(errno));
    return -1;
  }
  /* Held open so the master never sees a hangup while no tool has the pty open. */
  b->pty_slave = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  struct termios t;
  if (b->pty_slave < 0 || tcgetattr(b->pty_slave, &t)) {
    qe_set_error(e, "cannot open %s: %s", path, strerror(errno));
    return -1;
  }
  /* Raw: a cooked pty would echo the host's bytes back into the UART and rewrite CR/LF. The
   * master keeps the setting while no slave is open. */
  cfmakeraw(&t);
  tcsetattr(b->pty_slave, TCSANOW, &t);
  /* Not held when an open resets the board: the master's hangup is how an open is seen. */
  if (b->reset_on_open) close_fd(&b->pty_slave);
  return 0;
}

/* The DTR auto-reset of a Mega's USB-serial chip: the master reports POLLHUP while no slave is
 * open, so the end of a hangup is a tool opening the port. Returns whether a slave is open. */
static int watch_slave(qe_t *e) {
  qe_bridge_t *b = &e->bridge;
  if (!b->reset_on_open) return 1;
  struct pollfd p = {.fd = b->pty_master, .events = 0};
  int open = poll(&p, 1, 0) == 0;
  if (open && !b->slave_open) {
    /* what the previous tool sent was on the wire before this reset: it must not
     * reach the new session's bootloader */
    uint8_t buf[1024];
    while (read(b->pty_master, buf, sizeof buf) > 0)
      ;
    e->uart[0].rx.len = e->uart[0].rx.head = 0;
    avr_reset(e->avr);
  }
  if (!open && b->owner == QE_OWNER_PTY) b->owner = QE_OWNER_NONE; /* the tool closed the port */
  b->slave_open = open;
  return open;
}

static int open_tcp(qe_t *e, const char *bind_addr, int port, int *bound) {
  qe_bridge_t *b = &e->bridge;
  struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons(port)};
  if (inet_pton(AF_INET, bind_addr, &a.sin_addr) != 1) {
    qe_set_error(e, "bad bind address \"%s\" (an IPv4 address like 127.0.0.1)", bind_addr);
    return -1;
  }
  b->listen_fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  int one = 1;
  socklen_t alen = sizeof a;
  if (b->listen_fd < 0 || setsockopt(b->listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) ||
      bind(b->listen_fd, (struct sockaddr *)&a, sizeof a) || listen(b->listen_fd, 1) ||
      getsockname(b->listen_fd, (struct sockaddr *)&a, &alen)) {
    qe_set_error(e, "cannot listen on %s:%d: %s", bind_addr, port, strerror(errno));
    return -1;
  }
  *bound = ntohs(a.sin_port);
  return 0;
}

int qe_bridge_open(qe_t *e, int pty, const char *bind_addr, int tcp_port, qe_endpoints_t *out) {
  memset(out, 0, sizeof *out);
  if (e->bridge.pty_master >= 0 || e->bridge.listen_fd >= 0) {
    qe_set_error(e, "the bridge is already open");
    return QE_ERROR;
  }
  if ((pty && open_pty(e, out->pty, sizeof out->pty)) ||
      (tcp_port >= 0 &&
       open_tcp(e, bind_addr ? bind_addr : "127.0.0.1", tcp_port, &out->tcp_port))) {
    qe_bridge_close(e);
    memset(out, 0, sizeof *out);
    return QE_ERROR;
  }
  e->bridge.base_cycle = e->avr->cycle;
  e->bridge.base_wall = qe_wall_now();
  atomic_store(&e->bridge.stop, 0);
  return QE_OK;
}

void qe_bridge_close(qe_t *e) {
  qe_bridge_t *b = &e->bridge;
  close_fd(&b->client_fd);
  close_fd(&b->listen_fd);
  close_fd(&b->pty_slave);
  close_fd(&b->pty_master);
  b->slave_open = 0;
  b->owner = b->dropped_from = QE_OWNER_NONE;
}

void qe_bridge_stop(qe_t *e) { atomic_store(&e->bridge.stop, 1); }

static double idle_s(void) { return QE_BRIDGE_IDLE_MS / 1000.0; }

/* The owner, once its silence has not outlasted the idle time. */
static int owner(qe_t *e, double now) {
  qe_bridge_t *b = &e->bridge;
  if (b->owner != QE_OWNER_NONE && now - b->owner_seen >= idle_s()) b->owner = QE_OWNER_NONE;
  return b->owner;
}

static void drop_client(qe_t *e) {
  qe_bridge_t *b = &e->bridge;
  close_fd(&b->client_fd);
  if (b->owner == QE_OWNER_TCP) b->owner = QE_OWNER_NONE;
}

/* AVR transmissions go to the link's owner, or with none to both the pty and the TCP client;
 * nobody listening loses them, as a real UART with nothing attached would. */
static void forward_tx(qe_t *e) {
  qe_bridge_t *b = &e->bridge;
  uint8_t buf[4096];
  size_t n;
  int to = owner(e, qe_wall_now());
  while ((n = qe_uart_read(e, 0, buf, sizeof buf))) {
    /* with no slave open, the bytes would wait for the next tool that opens the port */
    int listening = (!b->reset_on_open || b->slave_open) && to != QE_OWNER_TCP;
    if (b->pty_master >= 0 && listening && write(b->pty_master, buf, n) < 0 && errno == EAGAIN &&
        b->pty_slave >= 0) {
      /* the pty is full because no tool reads it: drop the stale bytes */
      tcflush(b->pty_slave, TCIFLUSH);
      (void)!write(b->pty_master, buf, n);
    }
    if (b->client_fd >= 0 && to != QE_OWNER_PTY && send(b->client_fd, buf, n, MSG_NOSIGNAL) < 0 &&
        errno != EAGAIN)
      drop_client(e);
  }
}

/* Bytes from endpoint `from` reach the UART if it owns the link or nobody does. */
static void read_host(qe_t *e, int *fd, int from, double now) {
  qe_bridge_t *b = &e->bridge;
  uint8_t buf[1024];
  ssize_t n = read(*fd, buf, sizeof buf);
  if (n <= 0) {
    if (from == QE_OWNER_TCP && (n == 0 || (errno != EAGAIN && errno != EINTR))) drop_client(e);
    return;
  }
  if (from == QE_OWNER_TCP) b->client_seen = now;
  int held = owner(e, now);
  if (held != QE_OWNER_NONE && held != from) {
    if (b->dropped_from != from)
      fprintf(stderr,
              "quademu: dropped bytes from %s: %s owns the board link until "
              "it is idle for %d ms\n",
              owner_name[from], owner_name[held], QE_BRIDGE_IDLE_MS);
    b->dropped_from = from;
    return;
  }
  b->owner = from;
  b->owner_seen = now;
  b->dropped_from = QE_OWNER_NONE;
  qe_uart_write(e, 0, buf, n);
}

static void serve_fds(qe_t *e, double wait_s) {
  qe_bridge_t *b = &e->bridge;
  /* host bytes are read only while the AVR keeps up: the kernel then holds back the writer */
  short in = e->uart[0].rx.len < QE_BACKLOG ? POLLIN : 0;
  int pty = b->pty_master >= 0 && watch_slave(e) ? b->pty_master : -1;
  struct pollfd p[3] = {
      {.fd = pty, .events = in},
      {.fd = b->listen_fd, .events = POLLIN},
      {.fd = b->client_fd, .events = in},
  };
  long ns = wait_s * 1e9;
  struct timespec ts = {0, ns < QE_POLL_NS ? (ns > 0 ? ns : 0) : QE_POLL_NS};
  int ready = ppoll(p, 3, &ts, NULL);
  double now = qe_wall_now();
  if (b->client_fd >= 0 && now - b->client_seen >= idle_s()) {
    fprintf(stderr, "quademu: dropped the TCP client: nothing from it for %d ms\n",
            QE_BRIDGE_IDLE_MS);
    drop_client(e);
  }
  if (ready <= 0) return;
  if (p[0].revents & POLLIN && !(p[0].revents & POLLHUP))
    read_host(e, &b->pty_master, QE_OWNER_PTY, now);
  if (p[1].revents & POLLIN) {
    int c = accept4(b->listen_fd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (c >= 0 && b->client_fd >= 0) {
      /* One client at a time, and the first keeps the board: a second tool (a
       * `pid get` during a HIL session) must not cut the session's link. */
      close(c);
      fprintf(stderr, "quademu: refused a second TCP client: one is connected\n");
    } else if (c >= 0) {
      int one = 1;
      setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      b->client_fd = c;
      b->client_seen = now;
    }
  }
  if (b->client_fd >= 0 && p[2].revents & (POLLIN | POLLHUP | POLLERR))
    read_host(e, &b->client_fd, QE_OWNER_TCP, now);
}

int qe_bridge_run(qe_t *e, double realtime_factor, double wall_s) {
  qe_bridge_t *b = &e->bridge;
  double cps = e->avr->frequency * realtime_factor;
  double end = qe_wall_now() + wall_s;
  for (;;) {
    if (atomic_load(&b->stop)) return QE_STOPPED;
    double now = qe_wall_now();
    uint64_t target = b->base_cycle + (uint64_t)((now - b->base_wall) * cps);
    if (target > e->avr->cycle + QE_MAX_LAG_S * cps) {
      b->base_cycle = target = e->avr->cycle;
      b->base_wall = now;
    }
    /* a core that cannot keep the pace must still serve the fds every slice: a long
     * catch-up run would hold the host's bytes back for all of it */
    uint64_t slice = QE_POLL_NS * 1e-9 * cps;
    int behind = target > e->avr->cycle + slice;
    if (behind) target = e->avr->cycle + slice;
    int rc = qe_run_to(e, target);
    forward_tx(e);
    if (rc) return rc;
    if (now >= end) return QE_OK;
    serve_fds(e, behind ? 0 : end - now);
  }
}
