note: >-
  A stage of more than 256 durable_rules paths (one per rule, k for a condition that is an 'or' of k)
  is refused: a stage is one durable_rules ruleset, and durable_rules hangs near 512 paths in one. So
  is a rule base file over 1 MiB. Split the stage.
rules: |
  name: many
  version: "1"
  stages:
    - name: s
      rules: [
        {id: r1, then: [reject]}, {id: r2, then: [reject]}, {id: r3, then: [reject]}, {id: r4, then:
        [reject]}, {id: r5, then: [reject]}, {id: r6, then: [reject]}, {id: r7, then: [reject]}, {id: r8,
        then: [reject]}, {id: r9, then: [reject]}, {id: r10, then: [reject]}, {id: r11, then: [reject]},
        {id: r12, then: [reject]}, {id: r13, then: [reject]}, {id: r14, then: [reject]}, {id: r15, then:
        [reject]}, {id: r16, then: [reject]}, {id: r17, then: [reject]}, {id: r18, then: [reject]}, {id:
        r19, then: [reject]}, {id: r20, then: [reject]}, {id: r21, then: [reject]}, {id: r22, then:
        [reject]}, {id: r23, then: [reject]}, {id: r24, then: [reject]}, {id: r25, then: [reject]}, {id:
        r26, then: [reject]}, {id: r27, then: [reject]}, {id: r28, then: [reject]}, {id: r29, then:
        [reject]}, {id: r30, then: [reject]}, {id: r31, then: [reject]}, {id: r32, then: [reject]}, {id:
        r33, then: [reject]}, {id: r34, then: [reject]}, {id: r35, then: [reject]}, {id: r36, then:
        [reject]}, {id: r37, then: [reject]}, {id: r38, then: [reject]}, {id: r39, then: [reject]}, {id:
        r40, then: [reject]}, {id: r41, then: [reject]}, {id: r42, then: [reject]}, {id: r43, then:
        [reject]}, {id: r44, then: [reject]}, {id: r45, then: [reject]}, {id: r46, then: [reject]}, {id:
        r47, then: [reject]}, {id: r48, then: [reject]}, {id: r49, then: [reject]}, {id: r50, then:
        [reject]}, {id: r51, then: [reject]}, {id: r52, then: [reject]}, {id: r53, then: [reject]}, {id:
        r54, then: [reject]}, {id: r55, then: [reject]}, {id: r56, then: [reject]}, {id: r57, then:
        [reject]}, {id: r58, then: [reject]}, {id: r59, then: [reject]}, {id: r60, then: [reject]}, {id:
        r61, then: [reject]}, {id: r62, then: [reject]}, {id: r63, then: [reject]}, {id: r64, then:
        [reject]}, {id: r65, then: [reject]}, {id: r66, then: [reject]}, {id: r67, then: [reject]}, {id:
        r68, then: [reject]}, {id: r69, then: [reject]}, {id: r70, then: [reject]}, {id: r71, then:
        [reject]}, {id: r72, then: [reject]}, {id: r73, then: [reject]}, {id: r74, then: [reject]}, {id:
        r75, then: [reject]}, {id: r76, then: [reject]}, {id: r77, then: [reject]}, {id: r78, then:
        [reject]}, {id: r79, then: [reject]}, {id: r80, then: [reject]}, {id: r81, then: [reject]}, {id:
        r82, then: [reject]}, {id: r83, then: [reject]}, {id: r84, then: [reject]}, {id: r85, then:
        [reject]}, {id: r86, then: [reject]}, {id: r87, then: [reject]}, {id: r88, then: [reject]}, {id:
        r89, then: [reject]}, {id: r90, then: [reject]}, {id: r91, then: [reject]}, {id: r92, then:
        [reject]}, {id: r93, then: [reject]}, {id: r94, then: [reject]}, {id: r95, then: [reject]}, {id:
        r96, then: [reject]}, {id: r97, then: [reject]}, {id: r98, then: [reject]}, {id: r99, then:
        [reject]}, {id: r100, then: [reject]}, {id: r101, then: [reject]}, {id: r102, then: [reject]}, {id:
        r103, then: [reject]}, {id: r104, then: [reject]}, {id: r105, then: [reject]}, {id: r106, then:
        [reject]}, {id: r107, then: [reject]}, {id: r108, then: [reject]}, {id: r109, then: [reject]}, {id:
        r110, then: [reject]}, {id: r111, then: [reject]}, {id: r112, then: [reject]}, {id: r113, then:
        [reject]}, {id: r114, then: [reject]}, {id: r115, then: [reject]}, {id: r116, then: [reject]}, {id:
        r117, then: [reject]}, {id: r118, then: [reject]}, {id: r119, then: [reject]}, {id: r120, then:
        [reject]}, {id: r121, then: [reject]}, {id: r122, then: [reject]}, {id: r123, then: [reject]}, {id:
        r124, then: [reject]}, {id: r125, then: [reject]}, {id: r126, then: [reject]}, {id: r127, then:
        [reject]}, {id: r128, then: [reject]}, {id: r129, then: [reject]}, {id: r130, then: [reject]}, {id:
        r131, then: [reject]}, {id: r132, then: [reject]}, {id: r133, then: [reject]}, {id: r134, then:
        [reject]}, {id: r135, then: [reject]}, {id: r136, then: [reject]}, {id: r137, then: [reject]}, {id:
        r138, then: [reject]}, {id: r139, then: [reject]}, {id: r140, then: [reject]}, {id: r141, then:
        [reject]}, {id: r142, then: [reject]}, {id: r143, then: [reject]}, {id: r144, then: [reject]}, {id:
        r145, then: [reject]}, {id: r146, then: [reject]}, {id: r147, then: [reject]}, {id: r148, then:
        [reject]}, {id: r149, then: [reject]}, {id: r150, then: [reject]}, {id: r151, then: [reject]}, {id:
        r152, then: [reject]}, {id: r153, then: [reject]}, {id: r154, then: [reject]}, {id: r155, then:
        [reject]}, {id: r156, then: [reject]}, {id: r157, then: [reject]}, {id: r158, then: [reject]}, {id:
        r159, then: [reject]}, {id: r160, then: [reject]}, {id: r161, then: [reject]}, {id: r162, then:
        [reject]}, {id: r163, then: [reject]}, {id: r164, then: [reject]}, {id: r165, then: [reject]}, {id:
        r166, then: [reject]}, {id: r167, then: [reject]}, {id: r168, then: [reject]}, {id: r169, then:
        [reject]}, {id: r170, then: [reject]}, {id: r171, then: [reject]}, {id: r172, then: [reject]}, {id:
        r173, then: [reject]}, {id: r174, then: [reject]}, {id: r175, then: [reject]}, {id: r176, then:
        [reject]}, {id: r177, then: [reject]}, {id: r178, then: [reject]}, {id: r179, then: [reject]}, {id:
        r180, then: [reject]}, {id: r181, then: [reject]}, {id: r182, then: [reject]}, {id: r183, then:
        [reject]}, {id: r184, then: [reject]}, {id: r185, then: [reject]}, {id: r186, then: [reject]}, {id:
        r187, then: [reject]}, {id: r188, then: [reject]}, {id: r189, then: [reject]}, {id: r190, then:
        [reject]}, {id: r191, then: [reject]}, {id: r192, then: [reject]}, {id: r193, then: [reject]}, {id:
        r194, then: [reject]}, {id: r195, then: [reject]}, {id: r196, then: [reject]}, {id: r197, then:
        [reject]}, {id: r198, then: [reject]}, {id: r199, then: [reject]}, {id: r200, then: [reject]}, {id:
        r201, then: [reject]}, {id: r202, then: [reject]}, {id: r203, then: [reject]}, {id: r204, then:
        [reject]}, {id: r205, then: [reject]}, {id: r206, then: [reject]}, {id: r207, then: [reject]}, {id:
        r208, then: [reject]}, {id: r209, then: [reject]}, {id: r210, then: [reject]}, {id: r211, then:
        [reject]}, {id: r212, then: [reject]}, {id: r213, then: [reject]}, {id: r214, then: [reject]}, {id:
        r215, then: [reject]}, {id: r216, then: [reject]}, {id: r217, then: [reject]}, {id: r218, then:
        [reject]}, {id: r219, then: [reject]}, {id: r220, then: [reject]}, {id: r221, then: [reject]}, {id:
        r222, then: [reject]}, {id: r223, then: [reject]}, {id: r224, then: [reject]}, {id: r225, then:
        [reject]}, {id: r226, then: [reject]}, {id: r227, then: [reject]}, {id: r228, then: [reject]}, {id:
        r229, then: [reject]}, {id: r230, then: [reject]}, {id: r231, then: [reject]}, {id: r232, then:
        [reject]}, {id: r233, then: [reject]}, {id: r234, then: [reject]}, {id: r235, then: [reject]}, {id:
        r236, then: [reject]}, {id: r237, then: [reject]}, {id: r238, then: [reject]}, {id: r239, then:
        [reject]}, {id: r240, then: [reject]}, {id: r241, then: [reject]}, {id: r242, then: [reject]}, {id:
        r243, then: [reject]}, {id: r244, then: [reject]}, {id: r245, then: [reject]}, {id: r246, then:
        [reject]}, {id: r247, then: [reject]}, {id: r248, then: [reject]}, {id: r249, then: [reject]}, {id:
        r250, then: [reject]}, {id: r251, then: [reject]}, {id: r252, then: [reject]}, {id: r253, then:
        [reject]}, {id: r254, then: [reject]}, {id: r255, then: [reject]}, {id: r256, then: [reject]}, {id:
        r257, then: [reject]}
      ]
want_error:
  - "rules.yaml:4:5: E103 stage 's' has 257 rules making 257 durable_rules paths (one per rule, k for an 'or' of k), more than the 256 a stage may have: split it into stages"
