# The pthread runner, outside the core (include/dhpsf/threads.h):
#   build/libdhpsf_threads.a   ports/threads/threads.c
# Tools and tests link it through TOOL_LIBS; the core never does (test_noalloc
# checks that no core object references pthread_create).
THREADS_LIB := $(B)/libdhpsf_threads.a
THREADS_OBJ := $(B)/ports/threads/threads.o

$(THREADS_OBJ): ports/threads/threads.c include/dhpsf/threads.h include/dhpsf/dhpsf.h
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(PIC) $(STRICT) -D_DEFAULT_SOURCE -pthread -Iinclude -c $< -o $@

$(THREADS_LIB): $(THREADS_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

TOOL_LIBS := $(THREADS_LIB) $(TOOL_LIBS) -lpthread
lib: $(THREADS_LIB)
$(TOOLS) $(TESTS) $(B)/dhpsf-bench $(B)/dhpsf-stream: $(THREADS_LIB)

# installed with its header, which only a program that links it needs
.PHONY: install-threads
install: install-threads
install-threads: $(THREADS_LIB)
	install -d $(DESTDIR)$(LIBDIR) $(DESTDIR)$(INCLUDEDIR)/dhpsf
	install -m 644 $(THREADS_LIB) $(DESTDIR)$(LIBDIR)/
	install -m 644 include/dhpsf/threads.h $(DESTDIR)$(INCLUDEDIR)/dhpsf/
